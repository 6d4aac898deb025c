"""rotsim.sim: the data pipeline, one folder per stage (docs/design.md, "Architecture").

Importing ``sim`` or any stage but ``render`` touches no OpenGL: the GL platform is chosen when
``sim.render`` is first imported (sim/render/__init__.py).
"""
