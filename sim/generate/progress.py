"""The generator's progress bar (frames, rate and ETA) and its one line on what a resume keeps."""

from __future__ import annotations

from tqdm import tqdm

from sim.generate.config import GenerateConfig
from sim.generate.driver import Plan


class GenerateProgress:
    """``driver.run``'s callbacks for one dataset: ``on_plan`` opens the bar at the frames the
    kept shards hold (and says what is kept or damaged), ``on_frames`` advances it; ``close``
    when the run ends, whatever way."""

    def __init__(self, config: GenerateConfig, desc: str = "sim-generate"):
        self.config, self.desc = config, desc
        self.bar: tqdm | None = None

    def on_plan(self, plan: Plan) -> None:
        config, kept = self.config, plan.kept
        self.bar = tqdm(total=config.frames, initial=sum(config.shard_frames(k) for k in kept),
                        unit="frame", desc=self.desc, smoothing=0.05)
        damaged = [f"shard {k}: {r}" for k, r in plan.reasons.items() if r != "missing"]
        if kept or damaged:
            tqdm.write(f"resuming: {len(kept)} complete shards kept, {len(plan.todo)} to generate"
                       + (f" ({'; '.join(damaged)})" if damaged else ""))

    def on_frames(self, n: int) -> None:
        self.bar.update(n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
