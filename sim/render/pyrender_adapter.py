"""Every use of pyrender's private parts, in one place.

Written against pyrender-maintained 1.0.1 (``TESTED_VERSION``; pyproject.toml pins the range).
The rest of the project talks to ``Offscreen``'s public methods only. What is overridden or
read, and why:

- ``Renderer._program_cache`` is replaced by ``StableProgramCache`` (the OSMesa leak);
- ``Renderer._configure_forward_pass_viewport`` is extended: it sets or clears a scissor box
  and the OR logic operation;
- ``Renderer._forward_pass`` is replaced, for a pass with a draw list only, by a loop over that
  list (each mesh with its own colour and projection), which calls pyrender's own
  ``_get_primitive_program`` and ``_bind_and_draw_primitive`` for every primitive;
- ``Renderer._read_main_framebuffer`` (offscreen platforms such as EGL) resolves only a region
  pass's box from ``_main_fb_ms`` into ``_main_fb``, where ``Offscreen.render_region`` reads
  it (framebuffer 0 on OSMesa, which has no offscreen framebuffer in pyrender);
- ``OffscreenRenderer._create`` builds ``RegionRenderer`` instead of pyrender's renderer;
- ``OffscreenRenderer._platform`` / ``_renderer`` are used to make the context current and to
  run region passes.

``missing_internals`` lists what of that is gone; ``Offscreen`` refuses to start without it,
so a pyrender release that renames an internal fails loudly instead of rendering wrongly.
"""

from __future__ import annotations

import inspect

import numpy as np
import pyrender
from OpenGL import GL
from pyrender.constants import ProgramFlags
from pyrender.shader_program import ShaderProgramCache

TESTED_VERSION = "1.0.1"

#: (class, method) pairs the adapter overrides or calls.
CLASS_INTERNALS = (
    (pyrender.Renderer, "_configure_forward_pass_viewport"),
    (pyrender.Renderer, "_forward_pass"),
    (pyrender.Renderer, "_read_main_framebuffer"),
    (pyrender.Renderer, "_get_primitive_program"),
    (pyrender.Renderer, "_bind_and_draw_primitive"),
    (pyrender.OffscreenRenderer, "_create"),
    (ShaderProgramCache, "get_program"),
    (ShaderProgramCache, "clear"),
)
#: attributes of a ``pyrender.Renderer`` (set in its ``__init__``, no context needed).
RENDERER_INTERNALS = ("_program_cache", "_main_fb", "_main_fb_ms")
#: attributes of an ``OffscreenRenderer`` and methods of its ``_platform``.
OFFSCREEN_INTERNALS = ("_platform", "_renderer")
PLATFORM_INTERNALS = ("make_current", "make_uncurrent", "supports_framebuffers")
GET_PROGRAM_PARAMETERS = ["self", "vertex_shader", "fragment_shader", "geometry_shader",
                          "defines"]


class PyrenderInternalsError(RuntimeError):
    """The installed pyrender lacks an internal this adapter overrides or reads."""


def missing_internals(offscreen: pyrender.OffscreenRenderer | None = None) -> list[str]:
    """Names of the pyrender internals the adapter needs that are gone (empty when all are
    there); with ``offscreen``, its instance attributes and its platform are checked too."""
    missing = [f"{cls.__name__}.{name}" for cls, name in CLASS_INTERNALS
               if not callable(getattr(cls, name, None))]
    get_program = getattr(ShaderProgramCache, "get_program", None)
    if callable(get_program) and \
            list(inspect.signature(get_program).parameters) != GET_PROGRAM_PARAMETERS:
        missing.append(f"ShaderProgramCache.get_program({', '.join(GET_PROGRAM_PARAMETERS[1:])})")
    plain = pyrender.Renderer(1, 1)
    missing += [f"Renderer.{n}" for n in RENDERER_INTERNALS if not hasattr(plain, n)]
    if hasattr(plain, "_program_cache") and \
            not isinstance(plain._program_cache, ShaderProgramCache):
        missing.append("Renderer._program_cache (a ShaderProgramCache)")
    if offscreen is not None:
        missing += [f"OffscreenRenderer.{n}" for n in OFFSCREEN_INTERNALS
                    if not hasattr(offscreen, n)]
        platform = getattr(offscreen, "_platform", None)
        missing += [f"Platform.{n}" for n in PLATFORM_INTERNALS
                    if not callable(getattr(platform, n, None))]
    return sorted(set(missing))


def _require(missing: list[str]) -> None:
    if missing:
        raise PyrenderInternalsError(
            f"pyrender-maintained {_installed_version()} lacks {', '.join(missing)}: "
            f"sim/render/pyrender_adapter.py was written against {TESTED_VERSION}; install that "
            "version (pip install 'pyrender-maintained==1.0.1')")


def _installed_version() -> str:
    from importlib import metadata

    try:
        return metadata.version("pyrender-maintained")
    except metadata.PackageNotFoundError:
        return "(not installed)"


class StableProgramCache(ShaderProgramCache):
    """pyrender's shader cache without the leak (pyrender-maintained 1.0.1).

    pyrender keys programs by ``OpenGL.contextdata.getContext()``, which under OSMesa is a new
    object on every call: every render compiled a new shader program (about 3 MB each). One
    renderer owns one context, so the key leaves the context out. Overrides ``get_program``
    and ``clear`` with 1.0.1's signatures.
    """

    def __init__(self):
        super().__init__()
        self._stable = {}

    def get_program(self, vertex_shader, fragment_shader, geometry_shader=None, defines=None):
        key = (vertex_shader, fragment_shader, geometry_shader,
               tuple(sorted((defines or {}).items())))
        if key not in self._stable:
            self._stable[key] = super().get_program(
                vertex_shader, fragment_shader, geometry_shader, defines)
        return self._stable[key]

    def clear(self):
        super().clear()
        self._stable = {}


#: one mesh of a draw-list pass: (node, (r, g, b) colour in 0..255, (4, 4) OpenGL projection)
Draw = tuple[pyrender.Node, tuple[int, int, int], np.ndarray]


class RegionRenderer(pyrender.Renderer):
    """pyrender's renderer with the stable shader cache, an OR-combining mode, region passes
    (drawn inside a scissor box, into the framebuffer pyrender's whole passes use) and
    draw-list passes (the segmentation pass of given meshes, each with its own projection)."""

    def __init__(self, width, height):
        super().__init__(width, height)
        # 1.0.1 builds its cache in __init__ and reads self._program_cache everywhere after.
        self._program_cache = StableProgramCache()
        self.union_mode = False
        self.region: tuple[int, int, int, int] | None = None  # GL x, y (from bottom), w, h
        self.draws: list[Draw] | None = None

    def _forward_pass(self, scene, flags, seg_node_map=None):
        # 1.0.1's segmentation pass, with its loop over the scene's sorted nodes replaced by a
        # loop over the draw list, which may hold a node more than once (once per projection).
        # Per primitive it binds the same program and sets the same V, P, color and (through
        # _bind_and_draw_primitive) M and GL state as 1.0.1, so a mesh covers the same pixels;
        # the program is bound and V and P set only when they change. The draw order does not
        # matter to the OR mode this is used with.
        if self.draws is None:
            return super()._forward_pass(scene, flags, seg_node_map)
        if not flags & pyrender.RenderFlags.SEG:
            raise ValueError("a draw-list pass is a segmentation pass (RenderFlags.SEG)")
        self._configure_forward_pass_viewport(flags)
        GL.glClearColor(0.0, 0.0, 0.0, 1.0)
        GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
        GL.glDisable(GL.GL_MULTISAMPLE)
        V = np.linalg.inv(scene.get_pose(scene.main_camera_node))
        program = bound_P = None
        for node, colour, P in self.draws:
            if not node.mesh.is_visible:
                continue
            pose = scene.get_pose(node)
            for primitive in node.mesh.primitives:
                primitive_program = self._get_primitive_program(primitive, flags,
                                                                ProgramFlags.USE_MATERIAL)
                if primitive_program is not program:
                    program, bound_P = primitive_program, None
                    program._bind()
                    program.set_uniform("V", V)
                if P is not bound_P:
                    program.set_uniform("P", P)
                    bound_P = P
                program.set_uniform("color", np.asanyarray(colour) / 255.0)
                self._bind_and_draw_primitive(primitive=primitive, pose=pose, program=program,
                                              flags=flags)
        if program is not None:
            program._unbind()
        GL.glFlush()
        if flags & pyrender.RenderFlags.OFFSCREEN:
            return self._read_main_framebuffer(scene, flags)
        return None

    def _configure_forward_pass_viewport(self, flags):
        # 1.0.1: called by _forward_pass before it clears and draws; it binds the draw
        # framebuffer (the multisample one offscreen, else 0) and sets viewport and depth
        # state. Extended here, after pyrender's own setup, so that the clear and the draw
        # see the scissor and the logic operation. A region pass draws into the same
        # framebuffer as a whole pass: framebuffer 0 and a framebuffer object may break
        # rasterisation ties differently (seen under OSMesa: one pixel in ~500 silhouettes).
        super()._configure_forward_pass_viewport(flags)
        if self.region is not None:
            GL.glEnable(GL.GL_SCISSOR_TEST)
            GL.glScissor(*self.region)
        else:
            GL.glDisable(GL.GL_SCISSOR_TEST)
        if self.union_mode:
            GL.glDisable(GL.GL_DEPTH_TEST)
            GL.glDepthMask(GL.GL_FALSE)  # no depth: the clear leaves it alone too
            GL.glEnable(GL.GL_COLOR_LOGIC_OP)
            GL.glLogicOp(GL.GL_OR)
        else:
            GL.glDisable(GL.GL_COLOR_LOGIC_OP)

    def _read_main_framebuffer(self, scene, flags):
        # 1.0.1: called at the end of an offscreen _forward_pass; it resolves the multisample
        # framebuffer (_main_fb_ms) into _main_fb and reads all of colour and depth. A region
        # pass resolves its box only, as pyrender does (colour, GL_LINEAR), and leaves the
        # reading to Offscreen.render_region.
        if self.region is None:
            return super()._read_main_framebuffer(scene, flags)
        x, y, w, h = self.region
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self._main_fb_ms)
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, self._main_fb)
        GL.glBlitFramebuffer(x, y, x + w, y + h, x, y, x + w, y + h, GL.GL_COLOR_BUFFER_BIT,
                             GL.GL_LINEAR)
        return None


class Offscreen(pyrender.OffscreenRenderer):
    """pyrender's offscreen renderer (any platform) with region passes and the OR mode."""

    def __init__(self, width: int, height: int):
        _require(missing_internals())
        super().__init__(width, height)
        _require(missing_internals(self))

    def _create(self):
        # 1.0.1: _create makes the platform's context current and builds self._renderer;
        # the renderer is swapped for ours while the context is current.
        super()._create()
        self._renderer = RegionRenderer(self.viewport_width, self.viewport_height)

    def render_union(self, scene: pyrender.Scene, draws: list[Draw],
                     box: tuple[int, int, int, int], channels: int) -> np.ndarray:
        """A region pass (``render_region``) of the draw list only, each mesh with its own
        colour and projection, with the depth test off and the colours OR-combined:
        (h, w, channels) uint8."""
        renderer = self._renderer
        renderer.union_mode, renderer.draws = True, draws
        try:
            return self.render_region(scene, pyrender.RenderFlags.SEG, {}, box, channels)
        finally:
            renderer.union_mode, renderer.draws = False, None

    def render_region(self, scene: pyrender.Scene, flags: int, seg_node_map: dict,
                      box: tuple[int, int, int, int], channels: int) -> np.ndarray:
        """Rasterise only the image box ``box`` = (x, y, w, h) (pixels, y down from the top)
        and read back that box's colour: (h, w, channels) uint8, channels 1 (red), 3 (rgb)
        or 4 (rgba). No depth is read."""
        x, y, w, h = box
        formats = {1: GL.GL_RED, 3: GL.GL_RGB, 4: GL.GL_RGBA}
        if channels not in formats:
            raise ValueError(f"channels: expected 1, 3 or 4, got {channels}")
        renderer = self._renderer
        y_gl = self.viewport_height - y - h
        self._platform.make_current()
        renderer.viewport_width, renderer.viewport_height = (self.viewport_width,
                                                             self.viewport_height)
        renderer.region = (x, y_gl, w, h)
        # the framebuffer pyrender's own pass would use: its framebuffer object where the
        # platform supports one (EGL), else framebuffer 0 (OSMesa), as in OffscreenRenderer.render
        offscreen = self._platform.supports_framebuffers()
        flags = flags | pyrender.RenderFlags.OFFSCREEN if offscreen else \
            flags & ~pyrender.RenderFlags.OFFSCREEN
        try:
            renderer.render(scene, flags, seg_node_map)
            GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, renderer._main_fb if offscreen else 0)
            GL.glPixelStorei(GL.GL_PACK_ALIGNMENT, 1)
            buf = GL.glReadPixels(x, y_gl, w, h, formats[channels], GL.GL_UNSIGNED_BYTE)
        finally:
            renderer.region = None
            self._platform.make_uncurrent()
        return np.flip(np.frombuffer(buf, np.uint8).reshape(h, w, channels), axis=0)

    @property
    def platform_name(self) -> str:
        """The OpenGL platform of this context: the name of pyrender's platform module ("egl",
        "osmesa")."""
        return type(self._platform).__module__.rsplit(".", 1)[-1]

    def renderer_name(self) -> str:
        """The OpenGL renderer string of this context (e.g. "llvmpipe (LLVM 19.1.7, 256 bits)")."""
        self._platform.make_current()
        try:
            name = GL.glGetString(GL.GL_RENDERER)
        finally:
            self._platform.make_uncurrent()
        return name.decode() if isinstance(name, bytes) else str(name)
