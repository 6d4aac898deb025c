"""Models to score with ``eval-run --model examples.MODULE:factory`` (eval/method.py): small,
readable baselines, not part of the installed package."""
