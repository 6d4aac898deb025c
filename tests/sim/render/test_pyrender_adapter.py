"""sim/render/pyrender_adapter.py: the pyrender internals it overrides or reads are there, and a
missing one stops the renderer with a message naming it."""

from __future__ import annotations

from importlib import metadata

import pytest

from sim.core.camera import Intrinsics
from sim.render.pyrender_adapter import (
    TESTED_VERSION,
    Offscreen,
    PyrenderInternalsError,
    ShaderProgramCache,
    StableProgramCache,
    missing_internals,
    pyrender,
)
from sim.render.renderer import Renderer


def test_every_internal_the_adapter_needs_is_there():
    with Renderer(Intrinsics.ycbv()) as renderer:
        assert missing_internals(renderer._gl) == []
        assert isinstance(renderer._gl._renderer._program_cache, StableProgramCache)
    assert metadata.version("pyrender-maintained") == TESTED_VERSION


@pytest.mark.parametrize("cls, name", [
    (pyrender.Renderer, "_configure_forward_pass_viewport"),
    (pyrender.Renderer, "_read_main_framebuffer"),
    (pyrender.OffscreenRenderer, "_create"),
    (ShaderProgramCache, "get_program"),
])
def test_a_missing_internal_stops_the_renderer_by_name(monkeypatch, cls, name):
    monkeypatch.delattr(cls, name)
    assert f"{cls.__name__}.{name}" in missing_internals()
    with pytest.raises(PyrenderInternalsError, match=rf"lacks .*{name}.*{TESTED_VERSION}"):
        Offscreen(64, 48)


def test_a_changed_signature_is_reported(monkeypatch):
    monkeypatch.setattr(ShaderProgramCache, "get_program",
                        lambda self, shader_filenames, defines=None: None)
    assert any(m.startswith("ShaderProgramCache.get_program(") for m in missing_internals())


def test_a_renderer_attribute_that_is_gone_is_reported(monkeypatch):
    init = pyrender.Renderer.__init__

    def without_main_fb(self, *args, **kwargs):
        init(self, *args, **kwargs)
        del self._main_fb

    monkeypatch.setattr(pyrender.Renderer, "__init__", without_main_fb)
    assert "Renderer._main_fb" in missing_internals()
