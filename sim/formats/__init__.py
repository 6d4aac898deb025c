"""Dataset formats other tools read: YCB-Video and BOP, each with one reader and one writer.

``shard_frames`` walks a sim-generate dataset frame by frame for the writers; ``export_models``
picks the models every export writes (all 21 YCB-Video classes the catalogue holds, plus any
other class the data uses).
"""
