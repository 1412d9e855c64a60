"""The one place that chooses how 3D views are displayed.

Every notebook and widget asks :func:`configure` (or :func:`current`) instead of calling
``pyvista.set_jupyter_backend`` itself, so the choice is made once and can be changed
from one environment variable.

Backends
--------
``"trame"``
    Interactive pyvista view served by a trame server inside the kernel and shown in an
    iframe (JupyterLab in a browser). Needs the ``trame``, ``trame-vtk``,
    ``trame-vuetify`` and ``trame-pyvista`` packages.
``"static"``
    An off-screen VTK render turned into a PNG (``ipywidgets.Image`` in a notebook,
    a file on disk in scripts and tests). Needs no browser and no display: VTK renders
    through EGL (or OSMesa) off-screen.

Resolution order: the ``backend`` argument, then ``MIDSURF_3D_BACKEND``, then
``"static"`` when ``MIDSURF_FAST=1`` (the notebook tests), when ``PYVISTA_OFF_SCREEN`` is
true, or when trame is not importable, else ``"trame"``.

Local assets only: the trame backend serves everything the view needs from the installed
packages; :func:`local_assets_only` stops trame-vtklocal from downloading VTK's
WebAssembly bundle from the internet when pyvista starts its trame server, and
:func:`quiet_wasm_notice` hides the line trame-vtklocal prints about that folder.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import os
import re
import sys
import tempfile
import warnings
from pathlib import Path

__all__ = [
    "BACKENDS",
    "configure",
    "current",
    "fast_mode",
    "headless_vtk",
    "local_assets_only",
    "offline_html",
    "export_offline_html",
    "quiet_wasm_notice",
    "resolve",
    "trame_available",
]

BACKENDS = ("trame", "static")

_current: str | None = None


def _truthy(value: str | None) -> bool:
    return str(value).strip().lower() in {"1", "true", "yes", "on"}


def fast_mode() -> bool:
    """True when ``MIDSURF_FAST`` is set (notebooks use small data and a static 3D view)."""
    return _truthy(os.environ.get("MIDSURF_FAST"))


def trame_available() -> bool:
    """True when the pyvista trame integration (``trame_pyvista``) can be imported."""
    return all(importlib.util.find_spec(m) is not None for m in ("trame", "trame_vtk", "trame_pyvista"))


def headless_vtk() -> None:
    """Without a display, make VTK open its EGL window directly.

    VTK's Linux wheels try X first and print "bad X server connection" before falling
    back to EGL; naming the EGL window skips the attempt. Only done when ``libEGL`` is
    installed. Must run before the first render window exists; does nothing when
    ``DISPLAY`` is set or the variable already is.
    """
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or "VTK_DEFAULT_OPENGL_WINDOW" in os.environ:
        return
    import ctypes.util

    if ctypes.util.find_library("EGL"):  # otherwise leave VTK its own fallback (OSMesa)
        os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = "vtkEGLRenderWindow"


def local_assets_only() -> Path:
    """Keep pyvista's trame server from reaching the internet for VTK's WebAssembly bundle.

    pyvista's Jupyter trame server enables trame-vtklocal whenever it is installed (it
    comes with trame-pyvista), and trame-vtklocal then downloads ``vtk-wasm*.tar.gz`` from
    gitlab.kitware.com unless the bundle is already installed; offline, the failed
    download prints a traceback into the notebook some time after the cell ran. The kit's
    views render on the server and need no WebAssembly, so this points trame-vtklocal at a
    local folder (``VTK_WASM_DIR_OVERRIDE``), which it serves instead of downloading
    anything. A value the user set is kept. Returns the folder.
    """
    current = os.environ.get("VTK_WASM_DIR_OVERRIDE")
    if current and Path(current).is_dir():
        return Path(current)
    folder = Path(tempfile.gettempdir()) / "midsurf-vtk-wasm-local"
    folder.mkdir(exist_ok=True)
    os.environ["VTK_WASM_DIR_OVERRIDE"] = str(folder)
    return folder


#: Remote URLs vtk.js writes into an exported page (its favicon, fetched when the page
#: opens); :func:`offline_html` replaces them with an empty ``data:`` URL.
_REMOTE_ASSET = re.compile(r"https?://kitware\.github\.io/vtk-js/icon/favicon-[^`\"' )]*")


def offline_html(text: str) -> str:
    """An exported vtk.js page that fetches nothing: the remote favicon template replaced
    by ``data:,`` and an empty icon declared in ``<head>`` (so a browser does not ask for
    ``/favicon.ico`` either).

    >>> offline_html('<head></head>x="https://kitware.github.io/vtk-js/icon/favicon-16x16.png"')
    '<head><link rel="icon" href="data:,"></head>x="data:,"'
    """
    text = _REMOTE_ASSET.sub("data:,", text)
    if "<head>" in text and 'rel="icon"' not in text:
        text = text.replace("<head>", '<head><link rel="icon" href="data:,">', 1)
    return text


def export_offline_html(plotter, path) -> Path:
    """Write ``plotter``'s interactive page (vtk.js) to ``path`` with no network access,
    whatever the backend: trame-vtklocal is pointed at a local folder first
    (:func:`local_assets_only`) and the page is made :func:`offline_html`."""
    local_assets_only()
    trame = getattr(plotter, "trame", None)
    with quiet_wasm_notice():
        (trame.export_html if trame is not None else plotter.export_html)(str(path))
    p = Path(path)
    p.write_text(offline_html(p.read_text(encoding="utf-8", errors="surrogateescape")), encoding="utf-8",
                 errors="surrogateescape")  # fmt: skip
    return p


#: Start of the line trame-vtklocal prints (with ``print``, no logger) for a local bundle.
WASM_NOTICE = "Using wasm_dir: "


class _DropLines(io.TextIOBase):
    """A text stream that passes whole lines on to ``target`` except those starting with ``prefix``."""

    def __init__(self, target, prefix: str):
        self._target, self._prefix, self._pending = target, prefix, ""

    def writable(self) -> bool:
        return True

    def write(self, text: str) -> int:
        *lines, self._pending = (self._pending + text).split("\n")
        for line in lines:
            if not line.startswith(self._prefix):
                self._target.write(line + "\n")
        return len(text)

    def flush(self) -> None:
        if self._pending and not self._pending.startswith(self._prefix):
            self._target.write(self._pending)
        self._pending = ""
        self._target.flush()


@contextlib.contextmanager
def quiet_wasm_notice():
    """Hide trame-vtklocal's ``Using wasm_dir: ...`` lines printed inside the block.

    When pyvista starts its trame server, trame-vtklocal prints that line once per
    WebAssembly flavour (so twice, into the first interactive view's cell) for the local
    folder of :func:`local_assets_only`. It is a plain ``print``, not a logger, and says
    nothing a reader needs, so the viewer starts the server inside this block. Every other
    line written to ``sys.stdout`` passes through unchanged.

    >>> with quiet_wasm_notice():
    ...     print("Using wasm_dir: /tmp/x")
    ...     print("kept")
    kept
    """
    stream = _DropLines(sys.stdout, WASM_NOTICE)
    with contextlib.redirect_stdout(stream):
        try:
            yield
        finally:
            stream.flush()


def resolve(backend: str | None = None) -> str:
    """The backend that :func:`configure` would pick (see the module docstring)."""
    choice = backend or os.environ.get("MIDSURF_3D_BACKEND") or None
    if choice is None:
        off = _truthy(os.environ.get("PYVISTA_OFF_SCREEN"))
        choice = "static" if (fast_mode() or off or not trame_available()) else "trame"
    choice = choice.lower()
    if choice not in BACKENDS:
        raise ValueError(f"3D backend must be one of {BACKENDS}, got {choice!r}")
    if choice == "trame" and not trame_available():
        warnings.warn("trame-pyvista is not installed; using the static 3D backend", stacklevel=2)
        choice = "static"
    return choice


def configure(backend: str | None = None) -> str:
    """Choose the 3D backend once for this process and tell pyvista about it.

    Returns the backend name. Calling it again with another name switches.
    """
    global _current
    import pyvista

    headless_vtk()
    name = resolve(backend)
    if name == "static":
        pyvista.OFF_SCREEN = True
    else:
        # The trame iframe reaches the kernel's trame server on localhost; a proxied
        # deployment (JupyterHub) sets pyvista.global_theme.trame.server_proxy_enabled.
        local_assets_only()
        try:
            pyvista.set_jupyter_backend("trame")
        except Exception as exc:  # noqa: BLE001  # pragma: no cover - depends on the installed extras
            warnings.warn(f"trame backend unavailable ({exc}); using static", stacklevel=2)
            name = "static"
            pyvista.OFF_SCREEN = True
    _current = name
    return name


def current() -> str:
    """The configured backend (configuring it with the defaults on first use)."""
    return _current if _current is not None else configure()
