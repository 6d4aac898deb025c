"""rotsim.sim: assets, physics, cameras, rendering, occlusion, shards."""

from sim.gl import leave_out_pyrender_viewer, select_platform

# The OpenGL platform must be chosen before anything imports OpenGL (docs/design.md).
select_platform()
leave_out_pyrender_viewer()
