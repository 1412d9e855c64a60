"""FEA case study plumbing on a small plate: the right composition beats a wrong one."""

from __future__ import annotations

import numpy as np

from midsurf_lib.brep import model_from_shape, save_step
from midsurf_lib.compose import compose
from midsurf_lib.fea.case_study import case_figure, regenerate, run_case, write_case
from midsurf_lib.fea.config import FEAConfig
from midsurf_lib.midsurface import MidSurfaceConfig


def test_case_rows_figure_and_table(cq, tmp_path):
    part = cq.Workplane().box(40, 24, 4)
    step = save_step(part, tmp_path / "plate.step")
    model = model_from_shape(part, "plate")
    big = np.argsort(model.area)[-2:]  # the two 40 x 24 faces bound the wall
    comps = {"right": compose([tuple(big)]), "wrong": compose([(0, 1)])}  # 0, 1: the two 24 x 4 ends
    rows = run_case(step, model, comps, thickness_mm=4.0, config=FEAConfig(strict_rigid=False),
                    midsurface_config=MidSurfaceConfig(element_size=1.0))
    right, wrong = rows
    assert not right.error and right.freq_rel < 0.02 and right.n_components == 1
    assert wrong.error or wrong.freq_rel > 5 * right.freq_rel
    write_case(tmp_path / "out", tmp_path / "figs", {"plate": rows}, command="test")
    assert (tmp_path / "figs" / "fea_case.png").stat().st_size > 10_000
    table = (tmp_path / "figs" / "tables" / "fea_case.md").read_text()
    assert "| plate | - | right | 1 |" in table  # no family known for a hand-made part
    assert table.split("\n\n")[0].endswith("Command: `test`.")
    regenerate(tmp_path / "out", tmp_path / "figs2")
    assert (tmp_path / "figs2" / "fea_case.png").exists()
    # parts solved by different (resumed) calls: the caption names each command
    write_case(tmp_path / "out", tmp_path / "figs3", {"plate": rows}, command=["cmd-a", "cmd-b"])
    caption = (tmp_path / "figs3" / "tables" / "fea_case.md").read_text().split("\n\n")[0]
    assert caption.endswith("Commands: `cmd-a`; `cmd-b`.")
    assert case_figure({"plate": rows}) is not None
