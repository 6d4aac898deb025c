"""studies/04_bf16_products/study_precision.py: the verdict against the seed-to-seed spread."""



from tests.helpers import study_module


def test_study_precision_verdict_against_the_seed_spread():
    verdict = study_module("study_precision").verdict

    def runs(fp32, bf16):
        return [{"precision": p, "test_mean_deg": v} for p, vs in (("fp32", fp32),
                                                                  ("bf16", bf16)) for v in vs]
    assert verdict(runs([10.0, 12.0], [11.5, 12.5]))[0] == "within the seed-to-seed spread"
    text, spread, gap = verdict(runs([25.0, 26.04], [23.39, 23.2]))
    assert text == "outside the seed-to-seed spread, below float32's"
    assert round(spread, 2) == 1.04 and round(gap, 3) == -2.225
    assert verdict(runs([10.0, 10.5], [12.0, 12.0]))[0].endswith("above float32's")
