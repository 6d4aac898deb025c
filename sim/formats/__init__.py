"""Dataset formats other tools read, each with one reader and one writer:

- ``ycbv_reader`` / ``ycbv_writer``: YCB-Video (``data/SSSS/FFFFFF-*``, ``models/``,
  ``image_sets/``), as DenseFusion-style loaders and the YCB-Video toolbox read it;
- ``bop_reader`` / ``bop_writer``: BOP's scene-wise layout, as bop_toolkit documents it and
  BlenderProc writes it.

``source`` is what the writers read from a sim-generate dataset (frames in order, cameras, the
models to export); ``silhouettes`` renders objects alone where a file holds no mask or count.
"""
