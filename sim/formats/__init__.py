"""Dataset formats other tools read, each with one reader and one writer:

- ``ycbv_reader`` / ``ycbv_writer``: YCB-Video (``data/SSSS/FFFFFF-*``, ``models/``,
  ``image_sets/``), as DenseFusion-style loaders and the YCB-Video toolbox read it;
- ``bop_reader`` / ``bop_writer``: BOP's scene-wise layout, as bop_toolkit documents it and
  BlenderProc writes it.

``dataset_frames`` is what the writers read from a sim-generate dataset (frames in order,
cameras, the models to export); ``ycbv_occlusion`` gives YCB-Video frames their O by rendering.
Objects rendered alone, where a file holds no mask or count: ``sim.annotate.silhouettes``.
"""
