"""Canonical sanity parts, the real-part labeller, and the labelled real benchmark.

* Every canonical sanity part (:mod:`midsurf_lib.realbench.sanity`) must be paired
  group-exactly by the *shipped* scorer and by the labeller.
* The synth-3 canonical family writes labels that agree with its probes.
* The real benchmark's label files carry their provenance, the split never puts one
  source repository in two splits, and ``midsurf data stats`` reads the folder (these
  skip when ``../shared`` is absent, as in a user's clone).
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO
from midsurf_lib.brep import load_step
from midsurf_lib.compose import compose
from midsurf_lib.realbench.build import SPLIT_BY_REPO, source_group
from midsurf_lib.features.labeller import propose_relations
from midsurf_lib.realbench.sanity import reference_groups, sanity_parts, write_sanity_step

PARTS = sanity_parts()
REALBENCH = REPO / "data" / "realbench"
SHARED = REPO.parent / "shared"


@pytest.fixture(scope="module")
def sanity_models(tmp_path_factory):
    d = tmp_path_factory.mktemp("sanity")
    out = {}
    for part in PARTS:
        path = d / f"{part.name}.step"
        write_sanity_step(part, path)
        out[part.name] = load_step(path)
    return out


@pytest.fixture(scope="module", params=["midsurfnet.pt", "midsurfnet_real.pt"])
def shipped(request):
    """Both shipped checkpoints: the default (paper inputs) and the real-part variant."""
    from midsurf_lib.paths import WEIGHTS_DIR
    from midsurf_lib.pipeline import load_scorer

    return load_scorer(WEIGHTS_DIR / request.param)


def test_sanity_set_covers_the_issue_list():
    names = {p.name for p in PARTS}
    for want in ("plain_plate", "plate_drilled", "plate_countersunk", "plate_counterbored", "plate_slots",
                 "L_sharp", "L_radiused", "U_sharp", "U_radiused", "Z_sharp", "Z_radiused", "hat_sharp",
                 "hat_radiused", "shelled_box", "tube", "ribbed_panel", "plate_chamfered"):  # fmt: skip
        assert want in names


@pytest.mark.parametrize("part", PARTS, ids=[p.name for p in PARTS])
def test_reference_groups_are_distinct_faces(part, sanity_models):
    model = sanity_models[part.name]
    ref = reference_groups(part, model)
    assert len(ref) == len(part.groups)
    faces = [f for a, b in ref for f in (*a, *b)]
    assert len(faces) == len(set(faces)), "a probe landed on a face of another group"


@pytest.mark.parametrize("part", PARTS, ids=[p.name for p in PARTS])
def test_labeller_pairs_sanity_part_exactly(part, sanity_models):
    model = sanity_models[part.name]
    comp = compose(propose_relations(model).relations)
    assert comp.is_valid
    assert comp.groups == reference_groups(part, model)


@pytest.mark.parametrize("part", PARTS, ids=[p.name for p in PARTS])
def test_shipped_scorer_pairs_sanity_part_exactly(part, sanity_models, shipped):
    from midsurf_lib.pipeline import pair_model

    model = sanity_models[part.name]
    res = pair_model(model, shipped)
    assert res.composition.is_valid, f"non-bipartite: {res.composition.non_bipartite}"
    assert res.composition.groups == reference_groups(part, model)


def test_labeller_finds_no_wall_in_a_block(cq, tmp_path):
    from midsurf_lib.brep import save_step

    save_step(cq.Workplane().box(40, 40, 40).val().wrapped, tmp_path / "b.step")
    assert len(propose_relations(load_step(tmp_path / "b.step")).relations) == 0


def test_labeller_thickness_and_gauges_of_a_stepped_plate(cq, tmp_path):
    from midsurf_lib.brep import save_step

    wp = cq.Workplane().box(100, 60, 2).union(cq.Workplane().box(40, 60, 2).translate((-30, 0, 2)))
    save_step(wp.val().wrapped, tmp_path / "s.step")
    prop = propose_relations(load_step(tmp_path / "s.step"))
    assert len(prop.relations) >= 2
    assert np.allclose(sorted(prop.gauges), [2.0, 4.0], rtol=0.02)
    assert prop.category() == ("variable", True)


def test_canonical_family_labels_match_probes(tmp_path):
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.synth.canonical import generate_canonical

    generate_canonical(tmp_path / "c", 12, seed=11, progress=False)
    ds = Dataset(tmp_path / "c")
    assert len(ds.names()) == 12
    sp = ds.split()
    assert sum(len(v) for v in sp.values()) == 12
    types = {ds.meta(n).parameters["type"] for n in ds.names()}
    assert len(types) >= 3
    for name in ds.names():
        s = ds.sample(name)
        assert s.reference().is_valid
        if s.meta.parameters["type"] == "block":
            assert len(s.relations) == 0
        else:
            assert len(s.relations) >= 1
    # deterministic: the same seed gives the same labels
    generate_canonical(tmp_path / "d", 3, seed=11, progress=False)
    for name in Dataset(tmp_path / "d").names():
        assert (tmp_path / "c" / f"{name}.txt").read_text() == (tmp_path / "d" / f"{name}.txt").read_text()


# ------------------------------------------------------------- the committed real benchmark


def test_split_is_by_source_repository():
    for rel in ("realdata", "realdata_more"):
        tsv = SHARED / rel / "SOURCES.tsv"
        if not tsv.exists():
            pytest.skip("../shared absent")
    manifest = (REALBENCH / "manifest.tsv").read_text().splitlines()
    head = manifest[0].split("\t")
    rows = [dict(zip(head, line.split("\t"))) for line in manifest[1:]]
    by_group: dict[str, set] = {}
    for r in rows:
        if r["split"] != "skipped":
            by_group.setdefault(source_group(r["source_repo"]), set()).add(r["split"])
    assert by_group and all(len(v) == 1 for v in by_group.values())
    split = json.loads((REALBENCH / "split.json").read_text())
    for which, names in split.items():
        for n in names:
            meta = json.loads((REALBENCH / f"{n}.json").read_text())
            assert SPLIT_BY_REPO[source_group(meta["source"]["repo"])] == which


def test_every_label_file_records_its_provenance():
    metas = sorted(REALBENCH.glob("*.json"))
    metas = [m for m in metas if m.name not in ("split.json", "audit.json")]
    assert len(metas) >= 100
    for m in metas:
        d = json.loads(m.read_text())
        assert d["generator"] == "real"
        assert d["source"]["repo"] and d["source"]["license"] and d["source"]["content_hash"]
        assert d["labels"]["labeller"] and d["labels"]["procedure"]
        status = d["audit"]["status"]
        assert status in ("unaudited", "accepted", "corrected", "flagged") or status.startswith("stale (audited at ")
        if status in ("accepted", "corrected", "flagged"):
            # an audit that vouches for these labels looked at this labeller's proposal
            assert d["audit"]["labeller"] == d["labels"]["labeller"], m.name
        rel = (m.with_suffix(".txt")).read_text().split("\n")
        assert len([r for r in rel if r.strip()]) == len(d["labels"]["relation_thickness"])


def test_label_files_match_the_shared_parts():
    if not (SHARED / "realdata").is_dir():
        pytest.skip("../shared absent")
    from midsurf_lib.brep import file_hash

    for m in sorted(REALBENCH.glob("*.json"))[:200]:
        if m.name in ("split.json", "audit.json"):
            continue
        d = json.loads(m.read_text())
        step = m.with_suffix(".step")
        assert step.is_symlink()
        assert file_hash(step) == d["source"]["content_hash"], f"{step}: the shared part changed since labelling"


def test_data_stats_reads_the_real_benchmark():
    if not (SHARED / "realdata").is_dir():
        pytest.skip("../shared absent")
    out = subprocess.run([sys.executable, "-m", "midsurf_lib.cli", "data", "stats", str(REALBENCH)],
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "Total models" in out.stdout
    split = json.loads((REALBENCH / "split.json").read_text())
    assert " / ".join(str(len(split[k])) for k in ("train", "val", "test")) in out.stdout


def test_labeller_pairs_a_wall_split_into_narrow_tangent_strips(tmp_path):
    """A 90-degree curved sheet made of ten 2 mm legs and nine bends (all tangent): every
    strip is narrower than the 2 mm wall, so only the patch width (ray-gauge-2) sees one
    wide skin; the two ends and the two caps stay lateral."""
    from midsurf_lib.brep import save_step
    from midsurf_lib.synth.probes import open_profile

    ang = np.radians(np.arange(0, 91, 10.0))
    pts = [(12.0 * np.cos(a), 12.0 * np.sin(a)) for a in ang]
    save_step(open_profile(pts, radius=2.0, t=2.0, depth=40.0).val().wrapped, tmp_path / "c.step")
    model = load_step(tmp_path / "c.step")
    prop = propose_relations(model)
    comp = compose(prop.relations)
    assert comp.is_valid
    assert model.n_faces == 38 and len(comp.groups) == 17
    paired = {f for a, b in comp.groups for f in (*a, *b)}
    assert len(paired) == 34
    assert np.allclose(prop.gauges, [2.0], rtol=0.01)


def test_table_trains_the_learned_baselines_with_a_tag(tmp_path):
    """``--learned`` with ``--baselines mlp,uvnet``: rows carry the tag, the UV grids are
    cached by content hash, and a second call with ``--reuse`` keeps the rows."""
    import csv

    from conftest import SAMPLES

    from midsurf_lib.realbench import table

    if not (SAMPLES / "split.json").exists():
        pytest.skip("data/samples absent")
    cache, out = tmp_path / "cache", tmp_path / "tab"
    args = ["--data", str(SAMPLES), "--split", "test", "--cache", str(cache), "--no-rules", "--records", str(tmp_path / "rec"),
            "--learned", str(SAMPLES), "--baselines", "mlp,uvnet", "--baseline-epochs", "1", "--uvnet-epochs", "1",
            "--learned-tag", " (samples)", "--out", str(out)]  # fmt: skip
    assert table.main(args) == 0
    rows = list(csv.DictReader(open(out.with_suffix(".csv"))))
    assert [r["method"] for r in rows] == ["MLP on [c, x, eta] (samples)", "UV-Net-style encoder + pair head (samples)"]
    assert all(0.0 <= float(r["f1"]) <= 1.0 for r in rows)
    n_steps = len({p.name for p in SAMPLES.glob("*.step")})
    assert 0 < len(list((cache / "uv").glob("*.npy"))) <= n_steps
    assert table.main(["--data", str(SAMPLES), "--split", "test", "--cache", str(cache), "--no-rules", "--reuse",
                       "--records", str(tmp_path / "rec"), "--out", str(out)]) == 0  # fmt: skip
    assert [r["method"] for r in csv.DictReader(open(out.with_suffix(".csv")))] == [r["method"] for r in rows]


def test_parts_table_scores_parts_against_their_labels(tmp_path):
    """Labelled parts get ``groups / F1 / exact`` cells; an unknown part, or a file whose
    content differs from the labelled one, gets its group count only."""
    import shutil

    from conftest import SAMPLES

    from midsurf_lib.dataset import Dataset
    from midsurf_lib.pipeline import load_scorer
    from midsurf_lib.realbench.parts_table import part_rows

    if not (SAMPLES / "split.json").exists():
        pytest.skip("data/samples absent")
    bench = Dataset(SAMPLES)
    names = bench.names()[:2]
    for n in names:
        shutil.copy(SAMPLES / f"{n}.step", tmp_path / f"{n}.step")
    shutil.copy(SAMPLES / f"{names[0]}.step", tmp_path / "not_in_the_benchmark.step")
    shutil.copy(SAMPLES / f"{bench.names()[2]}.step", tmp_path / f"{bench.names()[3]}.step")  # same name, other file
    rows = {r["part"]: r for r in part_rows(tmp_path, [load_scorer()], bench, log=lambda *_: None)}
    assert len(rows) == 4
    for n in names:
        r = rows[n]
        assert r["labelled groups"] == len(bench.sample(n).reference().groups) and r["split"] in ("train", "val", "test")
        groups, f1, exact = r["MidSurfNet: groups / F1 / exact"].split(" / ")
        assert int(groups) >= 0 and 0.0 <= float(f1) <= 1.0 and exact in ("yes", "no")
        assert r["MidSurfer-style: groups / F1 / exact"].count(" / ") == 2 or r["MidSurfer-style: groups / F1 / exact"] == "failed"
    for n in ("not_in_the_benchmark", bench.names()[3]):
        assert rows[n]["labelled groups"] == "-" and rows[n]["MidSurfNet: groups / F1 / exact"].isdigit()
