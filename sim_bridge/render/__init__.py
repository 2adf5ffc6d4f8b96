"""Rendered camera images of the simulated hall (issue 6): see docs/camera.md."""

from sim_bridge.render.config import RenderConfig, render_camera
from sim_bridge.render.lighting import Lighting
from sim_bridge.render.renderer import RenderedView, Renderer

__all__ = ["Lighting", "RenderConfig", "RenderedView", "Renderer", "render_camera"]
