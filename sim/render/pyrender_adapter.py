"""Every use of pyrender's private parts, in one place.

Written against pyrender-maintained 1.0.1 (``TESTED_VERSION``; pyproject.toml pins the range).
The rest of the project talks to ``Offscreen``'s public methods only. What is overridden or
read, and why:

- ``Renderer._program_cache`` is replaced by ``StableProgramCache`` (the OSMesa leak), whose
  programs are ``FastProgram``s: ``ShaderProgram.set_uniform`` with the locations looked up
  once, ``ShaderProgram._load`` extended to edit flat.frag for the combined pass;
- ``Renderer._configure_forward_pass_viewport`` is extended: it sets or clears a scissor box
  and the OR logic operation;
- ``Renderer._forward_pass`` is replaced for segmentation passes, draw-list passes (each mesh
  with its own colour and projection) and the combined pass (flat colour with the instance id
  in alpha) by lean loops that bind the program pyrender's ``_get_primitive_program`` gives
  (looked up once per primitive) and draw as 1.0.1 does: its ``_sorted_mesh_nodes`` order,
  ``_get_camera_matrices``, ``_bind_texture`` / ``_reset_active_textures``, the primitives'
  ``_bind`` / ``_unbind``, and ``_bind_and_draw_primitive`` for points; other passes (realistic
  shading, pyrender's flat pass) are 1.0.1's own;
- ``Renderer._read_main_framebuffer`` (offscreen platforms such as EGL) resolves only a region
  pass's box from ``_main_fb_ms`` into ``_main_fb``, where ``Offscreen.render_region`` reads
  it (framebuffer 0 on OSMesa, which has no offscreen framebuffer in pyrender);
- ``OffscreenRenderer._create`` builds ``RegionRenderer`` instead of pyrender's renderer;
- ``OffscreenRenderer._platform`` / ``_renderer`` are used to make the context current, to
  run region and whole passes and to read back only what a pass needs.

``missing_internals`` lists what of that is gone; ``Offscreen`` refuses to start without it,
so a pyrender release that renames an internal fails loudly instead of rendering wrongly.
"""

from __future__ import annotations

import ctypes
import inspect
import os
import weakref

import cv2
import numpy as np
import pyrender
from OpenGL import GL
from OpenGL.raw.GL.VERSION import GL_2_0, GL_3_1
from pyrender.constants import GLTF, ProgramFlags, TexFlags
from pyrender.material import MetallicRoughnessMaterial, SpecularGlossinessMaterial
from pyrender.shader_program import ShaderProgram, ShaderProgramCache

TESTED_VERSION = "1.0.1"

#: (class, method) pairs the adapter overrides or calls.
CLASS_INTERNALS = (
    (pyrender.Renderer, "_configure_forward_pass_viewport"),
    (pyrender.Renderer, "_forward_pass"),
    (pyrender.Renderer, "_read_main_framebuffer"),
    (pyrender.Renderer, "_get_primitive_program"),
    (pyrender.Renderer, "_bind_and_draw_primitive"),
    (pyrender.Renderer, "_sorted_mesh_nodes"),
    (pyrender.Renderer, "_get_camera_matrices"),
    (pyrender.Renderer, "_bind_texture"),
    (pyrender.Renderer, "_reset_active_textures"),
    (pyrender.Primitive, "_bind"),
    (pyrender.Primitive, "_unbind"),
    (pyrender.OffscreenRenderer, "_create"),
    (ShaderProgramCache, "get_program"),
    (ShaderProgramCache, "clear"),
    (ShaderProgram, "_load"),
    (ShaderProgram, "_add_to_context"),
    (ShaderProgram, "set_uniform"),
    (ShaderProgram, "_in_context"),
    (ShaderProgram, "_bind"),
    (ShaderProgram, "_unbind"),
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


class FastProgram(ShaderProgram):
    """pyrender's shader program with its uniform locations looked up once.

    1.0.1's ``set_uniform`` asks OpenGL for the location on every call (most of a pass's
    Python time, with PyOpenGL's checks); the values set, their conversions and the GL calls
    that set them are 1.0.1's. ``frag_patch`` = (old, new, declaration) edits the fragment
    shader's text: ``old`` (once in it) becomes ``new`` and ``declaration`` goes before its
    ``out vec4 frag_color;`` (the combined colour-and-id pass's shader).
    """

    def __init__(self, vertex_shader, fragment_shader, geometry_shader=None, defines=None,
                 frag_patch: tuple[str, str, str] | None = None):
        super().__init__(vertex_shader, fragment_shader, geometry_shader, defines)
        self.frag_patch = frag_patch
        self._locations: dict[str, int] = {}

    def _add_to_context(self):
        self._locations = {}
        super()._add_to_context()

    def _load(self, shader_filename):
        text = super()._load(shader_filename)
        if self.frag_patch is None or shader_filename != self.fragment_shader:
            return text
        old, new, declaration = self.frag_patch
        out = "out vec4 frag_color;"
        if text.count(old) != 1 or text.count(out) != 1:
            raise PyrenderInternalsError(
                f"{os.path.basename(shader_filename)} of pyrender-maintained "
                f"{_installed_version()} is not 1.0.1's: it lacks {old!r} or {out!r}")
        return text.replace(old, new).replace(out, f"{declaration}\n{out}")

    def location(self, name: str) -> int:
        loc = self._locations.get(name)
        if loc is None:
            loc = self._locations[name] = GL.glGetUniformLocation(self._program_id, name)
        return loc

    def set_uniform(self, name, value, unsigned=False):
        # 1.0.1's set_uniform with the location cached: a name the program lacks (-1) is
        # skipped, as 1.0.1 does (it raises and catches), and so is a value it cannot set.
        # A (4, 4) matrix goes to glUniformMatrix4fv as float32, as PyOpenGL converts it for
        # 1.0.1, by the entry point itself (PyOpenGL's wrapper is most of the call's cost).
        loc = self.location(name)
        if loc == -1:
            return
        try:
            if isinstance(value, np.ndarray):
                if value.shape == (4, 4):
                    matrix = np.ascontiguousarray(value, np.float32)
                    _uniform_matrix4(loc, 1, GL.GL_TRUE, matrix.ctypes.data_as(_FLOAT_P))
                elif value.ndim == 1:
                    if np.issubdtype(value.dtype, np.unsignedinteger) or unsigned:
                        dtype, value = "u", value.astype(np.uint32)
                    elif np.issubdtype(value.dtype, np.integer):
                        dtype, value = "i", value.astype(np.int32)
                    else:
                        dtype, value = "f", value.astype(np.float32)
                        if value.shape[0] in _UNIFORM_FV:  # the entry point, as for (4, 4)
                            _UNIFORM_FV[value.shape[0]](loc, 1, value.ctypes.data_as(_FLOAT_P))
                            return
                    self._FUNC_MAP[(value.shape[0], dtype)](loc, 1, value)
                else:
                    self._FUNC_MAP[(value.shape[0], value.shape[1])](loc, 1, GL.GL_TRUE, value)
            elif isinstance(value, float):
                GL.glUniform1f(loc, value)
            elif isinstance(value, int):
                (GL.glUniform1ui if unsigned else GL.glUniform1i)(loc, value)
        except Exception:
            pass


_uniform_matrix4 = GL_2_0.glUniformMatrix4fv  # the entry points, without PyOpenGL's wrapper
_UNIFORM_FV = {3: GL_2_0.glUniform3fv, 4: GL_2_0.glUniform4fv}
_draw_arrays, _draw_elements = GL_3_1.glDrawArraysInstanced, GL_3_1.glDrawElementsInstanced
_FLOAT_P = ctypes.POINTER(ctypes.c_float)

#: The flat shader of the combined pass: pyrender's flat.frag with the instance id in alpha.
FLAT_IDS = "flat.frag+instance_id"
FLAT_IDS_PATCH = ("frag_color = clamp(base_color, 0.0, 1.0);",
                  "frag_color = vec4(clamp(base_color, 0.0, 1.0).rgb, instance_id);",
                  "uniform float instance_id;")


class StableProgramCache(ShaderProgramCache):
    """pyrender's shader cache without the leak (pyrender-maintained 1.0.1), of
    ``FastProgram``s.

    pyrender keys programs by ``OpenGL.contextdata.getContext()``, which under OSMesa is a new
    object on every call: every render compiled a new shader program (about 3 MB each). One
    renderer owns one context, so the key leaves the context out. Overrides ``get_program``
    and ``clear`` with 1.0.1's signatures. ``variant`` (FLAT_IDS or None), set by the
    renderer around a lookup, swaps flat.frag for the combined pass's shader.
    """

    def __init__(self):
        super().__init__()
        self._stable = {}
        self.variant: str | None = None

    def get_program(self, vertex_shader, fragment_shader, geometry_shader=None, defines=None):
        patch = None
        if self.variant == FLAT_IDS and fragment_shader == "flat.frag":
            fragment_shader, patch = FLAT_IDS, FLAT_IDS_PATCH
        key = (vertex_shader, fragment_shader, geometry_shader,
               tuple(sorted((defines or {}).items())))
        if key not in self._stable:
            paths = [None if f is None else os.path.join(self.shader_dir, f) for f in
                     (vertex_shader, "flat.frag" if patch else fragment_shader,
                      geometry_shader)]
            self._stable[key] = FastProgram(*paths, defines=dict(defines or {}),
                                            frag_patch=patch)
        return self._stable[key]

    def clear(self):
        super().clear()
        for program in self._stable.values():
            program.delete()
        self._stable = {}


#: one mesh of a draw-list pass: (node, (r, g, b) colour in 0..255, (4, 4) OpenGL projection)
Draw = tuple[pyrender.Node, tuple[int, int, int], np.ndarray]


class RegionRenderer(pyrender.Renderer):
    """pyrender's renderer with the stable shader cache, an OR-combining mode, region passes
    (drawn inside a scissor box, into the framebuffer pyrender's whole passes use), draw-list
    passes (the segmentation pass of given meshes, each with its own projection) and the
    combined pass (flat colour with each mesh's id in alpha, and depth).

    Segmentation, draw-list and combined passes are 1.0.1's forward pass with less Python per
    mesh: each primitive's program is looked up once (1.0.1 rebuilds its defines and asks
    OpenGL for the texture units on every draw), the camera's uniforms are set once per
    program and pass, and a segmentation draw sets its fixed GL state once per pass. The GL
    calls that reach the rasteriser, their values and their order are 1.0.1's.
    """

    def __init__(self, width, height):
        super().__init__(width, height)
        # 1.0.1 builds its cache in __init__ and reads self._program_cache everywhere after.
        self._program_cache = StableProgramCache()
        self.union_mode = False
        self.region: tuple[int, int, int, int] | None = None  # GL x, y (from bottom), w, h
        self.draws: list[Draw] | None = None
        self.ids: dict | None = None  # node -> id (1..255): the combined pass
        self._programs = weakref.WeakKeyDictionary()  # primitive -> {(flags, variant): program}

    def delete(self):
        self._programs = weakref.WeakKeyDictionary()
        super().delete()

    def program(self, primitive, flags, variant: str | None = None):
        """pyrender's program for a primitive and flags (``_get_primitive_program``), looked
        up once; ``variant`` FLAT_IDS: the combined pass's flat shader."""
        programs = self._programs.setdefault(primitive, {})
        key = (int(flags), variant)
        program = programs.get(key)
        if program is None or not program._in_context():
            self._program_cache.variant = variant
            try:
                program = self._get_primitive_program(primitive, flags,
                                                      ProgramFlags.USE_MATERIAL)
            finally:
                self._program_cache.variant = None
            programs[key] = program
        return program

    def _forward_pass(self, scene, flags, seg_node_map=None):
        if self.draws is not None:
            if not flags & pyrender.RenderFlags.SEG:
                raise ValueError("a draw-list pass is a segmentation pass (RenderFlags.SEG)")
            return self._lean_pass(scene, flags, self.draws)
        if self.ids is not None:
            if not flags & pyrender.RenderFlags.FLAT:
                raise ValueError("the combined pass is a flat pass (RenderFlags.FLAT)")
            return self._combined_pass(scene, flags)
        if flags & pyrender.RenderFlags.SEG and not flags & (
                pyrender.RenderFlags.VERTEX_NORMALS | pyrender.RenderFlags.FACE_NORMALS):
            V, P = self._get_camera_matrices(scene)
            draws = []
            for node in self._sorted_mesh_nodes(scene):
                if node in (seg_node_map or {}):
                    colour = seg_node_map[node]
                    if not isinstance(colour, (list, tuple, np.ndarray)):
                        colour = np.repeat(colour, 3)
                    draws.append((node, colour, P))
            return self._lean_pass(scene, flags, draws, V)
        return super()._forward_pass(scene, flags, seg_node_map)

    def _lean_pass(self, scene, flags, draws, V=None):
        # 1.0.1's segmentation pass, its loop over the scene's sorted nodes replaced by a loop
        # over the draw list (which may hold a node more than once, once per projection).
        # Per primitive: the program 1.0.1 would bind, V and P (set when they change), the
        # colour, M and the draw; the GL state 1.0.1's _bind_and_draw_primitive sets for a
        # segmentation draw is the same for every draw, so it is set once, before them.
        self._configure_forward_pass_viewport(flags)
        GL.glClearColor(0.0, 0.0, 0.0, 1.0)
        GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
        GL.glDisable(GL.GL_MULTISAMPLE)
        GL.glEnable(GL.GL_CULL_FACE)
        GL.glEnable(GL.GL_BLEND)
        GL.glCullFace(GL.GL_BACK)
        GL.glBlendFunc(GL.GL_ONE, GL.GL_ZERO)
        GL.glPolygonMode(GL.GL_FRONT_AND_BACK, GL.GL_FILL)
        GL.glDisable(GL.GL_PROGRAM_POINT_SIZE)
        if V is None:
            V = np.linalg.inv(scene.get_pose(scene.main_camera_node))
        program = None
        bound_P: dict = {}  # program -> the P it holds in this pass
        poses: dict = {}  # node -> its pose (a node may come once per tile)
        for node, colour, P in draws:
            if not node.mesh.is_visible:
                continue
            pose = poses.get(node)
            if pose is None:
                pose = poses[node] = scene.get_pose(node)
            colour = np.asanyarray(colour) / 255.0
            for primitive in node.mesh.primitives:
                primitive_program = self.program(primitive, flags)
                if primitive_program is not program:
                    program = primitive_program
                    program._bind()
                    if program not in bound_P:
                        program.set_uniform("V", V)
                if bound_P.get(program) is not P:
                    program.set_uniform("P", P)
                    bound_P[program] = P
                program.set_uniform("color", colour)
                if primitive.mode == GLTF.POINTS:  # 1.0.1's point size state
                    self._bind_and_draw_primitive(primitive=primitive, pose=pose,
                                                  program=program, flags=flags)
                    GL.glDisable(GL.GL_PROGRAM_POINT_SIZE)
                    continue
                program.set_uniform("M", pose)
                primitive._bind()
                _draw(primitive)
                primitive._unbind()
        if program is not None:
            program._unbind()
        GL.glFlush()
        if flags & pyrender.RenderFlags.OFFSCREEN:
            return self._read_main_framebuffer(scene, flags)
        return None

    def _combined_pass(self, scene, flags):
        # 1.0.1's flat forward pass (the same nodes in the same order, each primitive with the
        # program, uniforms, textures and draw call 1.0.1 gives it) with flat.frag's output
        # alpha replaced by the node's id / 255 and the clear's alpha by 0 (id 0). No
        # primitive is transparent (Offscreen.can_combine): flat.frag's alpha is 1 and
        # 1.0.1's blending of a BLEND material leaves the colour as drawn, so blending is off
        # here (the id must reach alpha as it is); culling is on, filling solid, as 1.0.1
        # sets them for a material that is neither double-sided nor wireframe.
        self._configure_forward_pass_viewport(flags)
        GL.glClearColor(*scene.bg_color[:3], 0.0)
        GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
        GL.glEnable(GL.GL_MULTISAMPLE)
        GL.glEnable(GL.GL_BLEND)
        GL.glBlendFunc(GL.GL_ONE, GL.GL_ZERO)
        GL.glPolygonMode(GL.GL_FRONT_AND_BACK, GL.GL_FILL)
        GL.glEnable(GL.GL_CULL_FACE)
        GL.glCullFace(GL.GL_BACK)
        GL.glDisable(GL.GL_PROGRAM_POINT_SIZE)
        V, P = self._get_camera_matrices(scene)
        cam_pos = scene.get_pose(scene.main_camera_node)[:3, 3]
        program = None
        camera_set = set()
        for node in self._sorted_mesh_nodes(scene):
            if not node.mesh.is_visible:
                continue
            value = self.ids[node] / 255.0
            pose = scene.get_pose(node)
            for primitive in node.mesh.primitives:
                primitive_program = self.program(primitive, flags, FLAT_IDS)
                if primitive_program is not program:
                    program = primitive_program
                    program._bind()
                    if program not in camera_set:
                        program.set_uniform("V", V)
                        program.set_uniform("P", P)
                        program.set_uniform("cam_pos", cam_pos)
                        camera_set.add(program)
                program.set_uniform("instance_id", value)
                program.set_uniform("M", pose)
                primitive._bind()
                self._bind_material(primitive.material, program)
                if primitive.mode == GLTF.POINTS:
                    GL.glEnable(GL.GL_PROGRAM_POINT_SIZE)
                    GL.glPointSize(self.point_size)
                _draw(primitive)
                if primitive.mode == GLTF.POINTS:
                    GL.glDisable(GL.GL_PROGRAM_POINT_SIZE)
                primitive._unbind()
                self._reset_active_textures()
        if program is not None:
            program._unbind()
        GL.glFlush()
        return None

    def _bind_material(self, material, program) -> None:
        # 1.0.1's _bind_and_draw_primitive for a material: its textures, in 1.0.1's order and
        # units, and its factors
        textures = ((TexFlags.NORMAL, "normalTexture", "normal_texture"),
                    (TexFlags.OCCLUSION, "occlusionTexture", "occlusion_texture"),
                    (TexFlags.EMISSIVE, "emissiveTexture", "emissive_texture"),
                    (TexFlags.BASE_COLOR, "baseColorTexture", "base_color_texture"),
                    (TexFlags.METALLIC_ROUGHNESS, "metallicRoughnessTexture",
                     "metallic_roughness_texture"),
                    (TexFlags.DIFFUSE, "diffuseTexture", "diffuse_texture"),
                    (TexFlags.SPECULAR_GLOSSINESS, "specularGlossinessTexture",
                     "specular_glossiness_texture"))
        tf = material.tex_flags
        for flag, attribute, uniform in textures:
            if tf & flag:
                self._bind_texture(getattr(material, attribute), f"material.{uniform}",
                                   program)
        program.set_uniform("material.emissive_factor", material.emissiveFactor)
        if isinstance(material, MetallicRoughnessMaterial):
            program.set_uniform("material.base_color_factor", material.baseColorFactor)
            program.set_uniform("material.metallic_factor", material.metallicFactor)
            program.set_uniform("material.roughness_factor", material.roughnessFactor)
        elif isinstance(material, SpecularGlossinessMaterial):
            program.set_uniform("material.diffuse_factor", material.diffuseFactor)
            program.set_uniform("material.specular_factor", material.specularFactor)
            program.set_uniform("material.glossiness_factor", material.glossinessFactor)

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


def _draw(primitive) -> None:
    """1.0.1's draw call of a bound primitive (_bind_and_draw_primitive's), by the entry
    points (their arguments are plain integers)."""
    n_instances = 1 if primitive.poses is None else len(primitive.poses)
    if primitive.indices is not None:
        _draw_elements(int(primitive.mode), int(primitive.indices.size), GL.GL_UNSIGNED_INT,
                       None, n_instances)
    else:
        _draw_arrays(int(primitive.mode), 0, len(primitive.positions), n_instances)


def linear_depth(buf, width: int, height: int, z_near: float, z_far: float | None
                 ) -> np.ndarray:
    """1.0.1's depth read-back conversion (``read_depth_buf``), element for element (the
    same float32 operations with the same operands, in place): the (H, W) float32 z-depth,
    image rows top down, 0 where nothing was drawn."""
    depth = np.flip(np.frombuffer(buf, np.float32).reshape(height, width), axis=0)
    empty = depth == 1.0
    ndc = np.multiply(2.0, depth)  # 1.0.1: 2.0 * depth - 1.0
    np.subtract(ndc, 1.0, out=ndc)
    with np.errstate(divide="ignore"):  # where nothing was drawn, set to 0 below
        if z_far is None:  # 1.0.1: 2 * z_near / (1.0 - ndc)
            np.subtract(1.0, ndc, out=ndc)
            np.divide(2 * z_near, ndc, out=ndc)
        else:  # 1.0.1: (2.0 * z_near * z_far) / (z_far + z_near - ndc * (z_far - z_near))
            np.multiply(ndc, z_far - z_near, out=ndc)
            np.subtract(z_far + z_near, ndc, out=ndc)
            np.divide(2.0 * z_near * z_far, ndc, out=ndc)
    ndc[empty] = 0.0
    return ndc


def read_pixels(x: int, y: int, w: int, h: int, fmt: int, dtype, channels: tuple = ()
                ) -> np.ndarray:
    """glReadPixels of a box into a new (h, w, *channels) array (rows bottom up, as GL reads
    them), without PyOpenGL's copy of the result into bytes."""
    out = np.empty((h, w, *channels), dtype)
    gl_type = GL.GL_FLOAT if out.dtype == np.float32 else GL.GL_UNSIGNED_BYTE
    GL.glReadPixels(x, y, w, h, fmt, gl_type, out)
    return out


#: glReadPixels formats by channel count
FORMATS = {1: GL.GL_RED, 3: GL.GL_RGB, 4: GL.GL_RGBA}


class Offscreen(pyrender.OffscreenRenderer):
    """pyrender's offscreen renderer (any platform) with region passes, the OR mode and the
    combined pass."""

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
        if channels not in FORMATS:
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
            buf = read_pixels(x, y_gl, w, h, FORMATS[channels], np.uint8, (channels,))
        finally:
            renderer.region = None
            self._platform.make_uncurrent()
        return np.flip(buf, axis=0)

    def render_full(self, scene: pyrender.Scene, flags: int, seg_node_map: dict | None = None,
                    channels: int = 3, depth: bool = True
                    ) -> tuple[np.ndarray, np.ndarray | None]:
        """A whole pass, as ``OffscreenRenderer.render``, reading back only what is asked:
        (H, W, channels) uint8 colour (channels 1, 3, or 4 with RenderFlags.RGBA) and the
        (H, W) float32 z-depth (None without ``depth``)."""
        if channels not in FORMATS:
            raise ValueError(f"channels: expected 1, 3 or 4, got {channels}")
        renderer = self._prepare()
        try:
            if self._platform.supports_framebuffers():  # pyrender's own read-back
                colour, depth_im = renderer.render(scene, flags | pyrender.RenderFlags.OFFSCREEN,
                                                   seg_node_map)
                return colour[:, :, :channels], depth_im if depth else None
            renderer.render(scene, flags, seg_node_map)
            return self._read_front(scene, channels, depth)
        finally:
            self._platform.make_uncurrent()

    def can_combine(self, scene: pyrender.Scene, ids: dict) -> bool:
        """Whether ``render_combined`` gives, for these ids, the colour of a flat pass and
        the instance image and depth of a segmentation pass: a platform without multisample
        framebuffers (OSMesa: pyrender's flat pass is not antialiased there), every mesh of
        the scene with an id, no transparent primitive (its blended colour would need the
        alpha the id takes), and no material that a flat draw treats otherwise than a
        segmentation draw (double-sided, wireframe)."""
        if self._platform.supports_framebuffers():
            return False
        for node in scene.mesh_nodes:
            if node not in ids or not 0 < ids[node] < 256:
                return False
            for primitive in node.mesh.primitives:
                material = primitive.material
                if primitive.is_transparent or material.doubleSided or material.wireframe:
                    return False
        return True

    def render_combined(self, scene: pyrender.Scene, ids: dict
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One flat pass with each mesh's id (1..255) in alpha (``can_combine`` must hold):
        (H, W, 3) uint8 colour, (H, W) uint8 ids (0 where nothing was drawn) and (H, W)
        float32 z-depth."""
        renderer = self._prepare()
        renderer.ids = ids
        try:
            renderer.render(scene, pyrender.RenderFlags.FLAT, None)
            rgba, depth = self._read_front(scene, 4, True, flip=False)
        finally:
            renderer.ids = None
            self._platform.make_uncurrent()
        rgba = cv2.flip(rgba, 0)  # rows top down, as np.flip: a fraction of numpy's copies
        return cv2.cvtColor(rgba, cv2.COLOR_RGBA2RGB), cv2.extractChannel(rgba, 3), depth

    def _prepare(self) -> RegionRenderer:
        # OffscreenRenderer.render's set-up (1.0.1), for a viewport that never changes size
        self._platform.make_current()
        renderer = self._renderer
        renderer.viewport_width, renderer.viewport_height = (self.viewport_width,
                                                             self.viewport_height)
        renderer.point_size = self.point_size
        return renderer

    def _read_front(self, scene, channels: int, depth: bool, flip: bool = True):
        # framebuffer 0, as 1.0.1's read_color_buf and read_depth_buf read it
        w, h = self.viewport_width, self.viewport_height
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, 0)
        GL.glReadBuffer(GL.GL_FRONT)
        GL.glPixelStorei(GL.GL_PACK_ALIGNMENT, 1)
        depth_im = None
        if depth:
            camera = scene.main_camera_node.camera
            depth_im = linear_depth(read_pixels(0, 0, w, h, GL.GL_DEPTH_COMPONENT, np.float32),
                                    w, h, camera.znear, camera.zfar)
        colour = read_pixels(0, 0, w, h, FORMATS[channels], np.uint8, (channels,))  # bottom up
        return (np.flip(colour, axis=0) if flip else colour), depth_im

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
