"""The notebooks' interactive 3D backend reaches nothing outside this machine.

pyvista's trame server (the ``trame`` backend of the notebooks) enables trame-vtklocal,
which downloads VTK's WebAssembly bundle from gitlab.kitware.com unless told where a local
one is; offline, the failed download printed a traceback into notebook 00.
:func:`midsurf_lib.viz.backend.configure` points it at a local folder. The check starts the
server the way a notebook cell does, in a fresh interpreter, and records every host name
that is looked up. trame-vtklocal then prints ``Using wasm_dir: ...`` (twice); the
viewer starts the server inside :func:`midsurf_lib.viz.backend.quiet_wasm_notice`, which
drops those lines.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from midsurf_lib.viz.backend import quiet_wasm_notice, trame_available

PROBE = textwrap.dedent(
    """
    import asyncio, json, socket
    LOCAL = {"127.0.0.1", "localhost", "::1", "0.0.0.0", "", None}
    looked_up = []
    _getaddrinfo = socket.getaddrinfo
    def getaddrinfo(host, *args, **kwargs):
        if host not in LOCAL:
            looked_up.append(host)
        return _getaddrinfo(host, *args, **kwargs)
    socket.getaddrinfo = getaddrinfo
    from midsurf_lib.viz.backend import configure, quiet_wasm_notice
    assert configure("trame") == "trame"
    from trame_pyvista.jupyter import launch_server
    async def main():
        with quiet_wasm_notice():  # as PairViewer starts it
            server = launch_server()
        await server.ready
        await asyncio.sleep(3)  # the download task ran here, after the server was up
    asyncio.run(main())
    print("LOOKUPS " + json.dumps(looked_up))
    print("UNFILTERED")  # the notice is real: a second server, without the filter, prints it
    from trame.widgets import vtklocal
    from trame_pyvista.widgets import get_server
    vtklocal.initialize(get_server("offline-probe-unfiltered"))
    """
)


@pytest.mark.skipif(not trame_available(), reason="trame-pyvista not installed")
def test_trame_server_downloads_nothing(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("MIDSURF_FAST", "VTK_WASM_DIR_OVERRIDE")}
    env["TMPDIR"] = str(tmp_path)
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=120, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("LOOKUPS ")]
    assert line, out.stdout[-2000:]
    assert json.loads(line[-1][len("LOOKUPS "):]) == [], "the trame server looked up a non-local host"
    filtered, _, unfiltered = out.stdout.partition("UNFILTERED")
    assert "Using wasm_dir" not in filtered, "the viewer's trame server start printed the wasm notice"
    assert unfiltered.count("Using wasm_dir: ") == 2, out.stdout[-2000:]
    assert "Traceback" not in out.stderr, out.stderr[-2000:]


def test_quiet_wasm_notice_drops_only_the_notice(capsys):
    with quiet_wasm_notice():
        print("before")
        print("Using wasm_dir: /tmp/midsurf-vtk-wasm-local")
        print("Using", "wasm_dir: /tmp/y")  # print writes the pieces separately
        print("partial", end="")
    print(" line")
    assert capsys.readouterr().out == "before\npartial line\n"
