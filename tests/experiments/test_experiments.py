"""The comparison suite (midsurf_lib.experiments) end to end on the bundled samples.

One MidSurfNet epoch and the classical rule pipeline on two test models, run as two
separate calls the way the full suite is run (one stage per process): each stage's
records keep the command that made them, the tables name those commands, the second
call loads the first call's stage instead of rerunning it, and `regenerate_figures`
rebuilds the tables from the records alone.
"""

from __future__ import annotations

import json

import pytest

from midsurf_lib.experiments import SuiteConfig, estimated_solid_dof, regenerate_figures, run_suite

from conftest import SAMPLES

pytestmark = pytest.mark.skipif(not (SAMPLES / "split.json").exists(), reason="data/samples not generated")


@pytest.fixture(scope="module")
def suite_dirs(tmp_path_factory):
    root = tmp_path_factory.mktemp("suite")
    base = dict(data=str(SAMPLES), cache=str(root / "cache"), out=str(root / "runs"), figures=str(root / "figures"),
                epochs=1, threads=1, max_models=2, realdata=None)  # fmt: skip
    run_suite(SuiteConfig(**base, stages=("midsurfnet",)), command="cmd-A")
    rows = run_suite(SuiteConfig(**base, stages=("midsurfnet", "rules")), command="cmd-B")
    return root, base, rows


def test_stages_record_their_own_command(suite_dirs):
    root, _, rows = suite_dirs
    info = {p.parent.name: json.loads(p.read_text())["info"] for p in (root / "runs").glob("**/records.json")}
    assert info["midsurfnet"]["command"] == "cmd-A"  # loaded by the second call, not rerun
    assert info["classical"]["command"] == "cmd-B"
    assert all(v["wall_s"] >= 0 for v in info.values())
    assert set(rows) == {"midsurfnet", "rules/classical", "rules/midsurfer", "rules/woo"}
    for r in rows.values():
        assert 0.0 <= r["f1"] <= 1.0


def test_table_captions_name_each_stage_command(suite_dirs):
    root, _, _ = suite_dirs
    md = (root / "figures" / "tables" / "table2_rule_based.md").read_text()
    caption, table = md.split("\n\n", 1)
    assert "`cmd-A`" in caption and "`cmd-B`" in caption
    assert "MidSurfNet" in table and "MidSurfer-style" in table
    assert (root / "figures" / "tables" / "table2_rule_based.csv").read_text().startswith("method,")
    faces = (root / "figures" / "tables" / "breakdown_faces.md").read_text()
    assert "`cmd-A`" in faces and "| bin | models |" in faces


def test_regenerate_figures_from_records(suite_dirs):
    root, base, _ = suite_dirs
    before = (root / "figures" / "tables" / "table2_rule_based.md").read_text()
    (root / "figures" / "tables" / "table2_rule_based.md").unlink()
    found = regenerate_figures(SuiteConfig(**base, stages=("midsurfnet", "rules")))
    assert "midsurfnet" in found and "rules/classical" in found
    assert (root / "figures" / "tables" / "table2_rule_based.md").read_text() == before


def test_a_call_with_fewer_stages_keeps_the_other_stages_in_the_tables(suite_dirs):
    root, base, _ = suite_dirs
    path = root / "figures" / "tables" / "table2_rule_based.md"
    before = path.read_text()
    rows = run_suite(SuiteConfig(**base, stages=("midsurfnet",)), command="cmd-C")
    assert set(rows) == {"midsurfnet"}  # what this call ran (loaded here)
    assert path.read_text() == before  # the rule rows of cmd-B are still in Table 2


def test_estimated_solid_dof_matches_the_box_it_was_measured_on():
    # 80x20x20 open box, t = 2 (tests/test_fea.py): 305,106 DOF for 10,112 mm^3 at 2 elements through
    assert estimated_solid_dof(10112.0, 2.0) == pytest.approx(305_106, rel=0.01)
    assert estimated_solid_dof(10112.0, 2.0, through=3) == pytest.approx(305_106 * 3.375, rel=0.01)


def test_table4_lists_each_rows_epochs_and_says_when_the_budgets_differ(tmp_path):
    """Ablation rows at a smaller budget than the shipped model's row are marked as such."""
    from types import SimpleNamespace

    from midsurf_lib.experiments import write_tables
    from midsurf_lib.metrics import PRF, ModelRecord

    def recs(tp, fp):
        return [ModelRecord("m0", "constant", 10, 4, PRF(tp, fp, 4 - tp), 0.9, tp == 4 and fp == 0, 1, 1, 1)]

    res = {  # in file order (as `midsurf figures` loads them), not the paper's
        "ablation/full_model": (recs(4, 0), {"method": "Full Model", "epochs": 3, "command": "cmd-abl"}),
        "ablation/w_o_shape": (recs(3, 1), {"method": "W/O Shape", "epochs": 3, "command": "cmd-abl"}),
        "midsurfnet": (recs(4, 0), {"method": "MidSurfNet", "epochs": 12, "command": "cmd-net"}),
    }
    suite = SimpleNamespace(cfg=SimpleNamespace(figures=str(tmp_path), data="d"), results=res, skipped={}, command="x")
    write_tables(suite, 60.0)
    md = (tmp_path / "tables" / "table4_ablations.md").read_text()
    assert "trained for 3 epochs each, not the 12 of the MidSurfNet row" in md
    assert "`cmd-abl`" in md and "`cmd-net`" in md
    lines = [ln for ln in md.splitlines() if ln.startswith("| W/O Shape") or ln.startswith("| MidSurfNet")]
    assert lines[0].rstrip(" |").endswith("3") and lines[1].rstrip(" |").endswith("12")
    methods = [ln.split("|")[1].strip() for ln in md.splitlines() if ln.startswith("| ") and "method" not in ln]
    assert methods == ["W/O Shape", "Full Model", "MidSurfNet"]  # the paper's order, the shipped model last
    # a 100-epoch shipped model: the paper's budget is not named twice
    res["midsurfnet"][1]["epochs"] = 100
    write_tables(suite, 60.0)
    md = (tmp_path / "tables" / "table4_ablations.md").read_text()
    assert "not the 100 of the MidSurfNet row (the shipped model), to fit" in md
    # same budget everywhere: no note
    res["midsurfnet"][1]["epochs"] = 3
    write_tables(suite, 60.0)
    assert "epochs each" not in (tmp_path / "tables" / "table4_ablations.md").read_text()


def test_ablation_rows_accept_names_or_slugs_and_reject_unknown_rows():
    from midsurf_lib.errors import MidSurfError
    from midsurf_lib.experiments import ablation_rows
    from midsurf_lib.scorer import ABLATIONS

    assert ablation_rows() == list(ABLATIONS)
    assert ablation_rows(["full_model", "W/O Criterion"]) == ["W/O Criterion", "Full Model"]
    with pytest.raises(MidSurfError, match="unknown ablation row.*'w_o_gate'.*known: w_o_criterion"):
        ablation_rows(["w_o_gate"])


def test_a_partial_midsurfnet_stage_is_marked_and_a_later_call_finishes_it(tmp_path):
    """`--max-epochs` records a partial stage; the next call resumes its training."""
    base = dict(data=str(SAMPLES), cache=str(tmp_path / "cache"), out=str(tmp_path / "runs"),
                figures=str(tmp_path / "figures"), epochs=2, threads=1, max_models=2, realdata=None)  # fmt: skip
    stage = tmp_path / "runs" / "midsurfnet"
    run_suite(SuiteConfig(**base, stages=("midsurfnet",), max_epochs=1), command="cmd-part")
    info = json.loads((stage / "records.json").read_text())["info"]
    assert info["partial"] is True and info["epochs_trained"] == 1 and info["epochs"] == 2
    caption = (tmp_path / "figures" / "tables" / "table3_learned_baselines.md").read_text().split("\n\n")[0]
    assert "MidSurfNet: 1 of 2 epochs (training not finished)" in caption
    run_suite(SuiteConfig(**base, stages=("midsurfnet",)), command="cmd-rest")
    info = json.loads((stage / "records.json").read_text())["info"]
    assert "partial" not in info and info["command"] == "cmd-rest"
    assert len((stage / "train" / "log.csv").read_text().strip().splitlines()) == 1 + 2  # header + 2 epochs
    caption = (tmp_path / "figures" / "tables" / "table3_learned_baselines.md").read_text().split("\n\n")[0]
    assert "MidSurfNet: 2 epochs." in caption


def test_max_epochs_zero_without_a_trained_epoch_is_a_clear_error(tmp_path):
    from midsurf_lib.errors import MidSurfError

    base = dict(data=str(SAMPLES), cache=str(tmp_path / "cache"), out=str(tmp_path / "runs"),
                figures=str(tmp_path / "figures"), epochs=2, threads=1, max_models=2, realdata=None)  # fmt: skip
    with pytest.raises(MidSurfError, match="no trained epoch"):
        run_suite(SuiteConfig(**base, stages=("midsurfnet",), max_epochs=0), command="cmd-zero")
    assert not (tmp_path / "runs" / "midsurfnet" / "records.json").exists()
    with pytest.raises(MidSurfError, match="max_epochs"):
        SuiteConfig(max_epochs=-1)
