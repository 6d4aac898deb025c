"""Rendering: the GL platform, the pyrender adapter, the renderer and turntable previews.

The OpenGL platform must be chosen before anything imports OpenGL (docs/design.md): this
package chooses it when it is first imported, before any of its modules imports pyrender, so
every module that renders imports it from here.
"""

from sim.render.platform import leave_out_pyrender_viewer, select_platform

select_platform()
leave_out_pyrender_viewer()
