"""Tests of the synthetic benchmark generator (midsurf_lib.synth)."""

from __future__ import annotations

import hashlib
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from OCP.BRepCheck import BRepCheck_Analyzer

from midsurf_lib.brep import load_step
from midsurf_lib.compose import compose
from midsurf_lib.dataset import Dataset, write_sample
from midsurf_lib.synth import generate as gen
from midsurf_lib.synth.audit import audit_dataset
from midsurf_lib.synth.labels import (
    LATERAL,
    MINUS,
    PLUS,
    RayConfig,
    Wall,
    WallBook,
    _Caster,
    cast_face_rays,
    cut,
    label_part,
    pair_score,
)
from midsurf_lib.synth.primitives import arc, cylinder, line, prism

SAMPLES = Path(__file__).resolve().parent.parent / "data" / "samples"
TINY = gen.GenerateConfig(n=4, seed=3, small=True, cover=True)


def _digest(root: Path) -> dict:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(root.iterdir()) if p.is_file()}


def _ray_ok(shape, fmap, relations, thickness, angles_deg) -> list:
    """Relations that fail the antiparallel-at-designed-thickness ray test."""
    caster = _Caster(shape, fmap)
    cfg = RayConfig()
    bad = []
    for (a, b), (lo, hi), ang in zip(relations, thickness, angles_deg):
        wall = Wall(lo, hi, math.radians(ang))
        s = max(pair_score(cast_face_rays(caster, int(a), cfg), int(b), wall, cfg),
                pair_score(cast_face_rays(caster, int(b), cfg), int(a), wall, cfg))
        if s <= 0:
            bad.append((int(a), int(b)))
    return bad


def test_l_bracket_labels_from_construction():
    """Two flanges and the bend pair up; the hole, rim and caps stay lateral."""
    book = WallBook()
    t, r = 2.0, 3.0
    a, b, c = book.new(t), book.new(t), book.new(t)
    loop = [
        line((r + t, 0), (40, 0), (a, MINUS)), line((40, 0), (40, t)), line((40, t), (r + t, t), (a, PLUS)),
        arc((r + t, r + t), r, -math.pi / 2, -math.pi, (c, PLUS)), line((t, r + t), (t, 30), (b, PLUS)),
        line((t, 30), (0, 30)), line((0, 30), (0, r + t), (b, MINUS)), arc((r + t, r + t), r + t, -math.pi, -math.pi / 2, (c, MINUS)),
    ]
    ts = cut(prism([loop], 25), [cylinder((20, -1, 12), (0, 1, 0), 3, 5)])
    res = label_part(ts, book)
    assert len(res.relations) == 3 and res.n_candidates == 3
    assert sorted(res.walls.tolist()) == [a, b, c]
    tagged_lateral = [i for i, tags in enumerate(ts.tags) if all(s == LATERAL for _, s in tags)]
    assert list(res.lateral) == tagged_lateral and len(tagged_lateral) == 5  # 2 caps, 2 ends, hole
    assert not set(res.relations.ravel()) & set(res.lateral)


def test_i_beam_one_to_two_groups():
    """The web splits each flange's inner skin: two one-to-two groups plus the web."""
    from midsurf_lib.synth import profiles

    p = profiles.ProfileParams("I", 60, 40, 3, 2, 2, 0.0, 100, (), ())
    part = profiles.build(p)
    res = label_part(part.shape, part.book)
    groups = compose(res.relations).groups
    sizes = sorted(sorted((len(x), len(y))) for x, y in groups)
    assert sizes == [[1, 1], [1, 2], [1, 2]]


@pytest.mark.parametrize("family", sorted(gen.FAMILIES))
def test_family_builds_valid_labelled_solid(family):
    module = gen.FAMILIES[family]
    kind = gen.FAMILY_KINDS[family][-1]
    for attempt in range(10):
        rng = np.random.default_rng([11, attempt])
        try:
            part = module.build(module.sample(rng, kind, small=True))
        except Exception:
            continue
        break
    else:
        pytest.fail(f"{family}: no build in 10 attempts")
    ts = part.shape
    assert BRepCheck_Analyzer(ts.shape).IsValid()
    assert gen._n_solids(ts.shape) == 1
    assert all(tags for tags in ts.tags), "every face carries a construction tag"
    res = label_part(ts, part.book)
    assert len(res.relations) >= 1
    assert compose(res.relations).is_valid
    # every relation joins the two sides of one wall
    for (a, b), w in zip(res.relations, res.walls):
        sides = {s for ww, s in ts.tags[a] if ww == w} | {s for ww, s in ts.tags[b] if ww == w}
        assert sides == {PLUS, MINUS}
    assert not set(res.relations.ravel().tolist()) & set(res.lateral)
    assert res.scores.max(axis=1).min() >= RayConfig().min_score


def test_labels_survive_step_round_trip(tmp_path):
    for index in (0, 5):
        m = gen.build_model(1, index, gen.GenerateConfig(small=True, cover=True))
        write_sample(tmp_path, "m", m.shape, m.relations, m.meta)
        model = load_step(tmp_path / "m.step")
        assert model.n_faces == m.meta.n_faces
        rel = Dataset(tmp_path).sample("m").relations
        assert np.array_equal(rel, m.relations)
        from midsurf_lib.brep import face_map

        bad = _ray_ok(model.shape, face_map(model.shape), rel, m.meta.extra["relation_thickness"], m.meta.extra["relation_max_angle_deg"])
        assert not bad, f"model {index}: relations fail after reload: {bad}"


def test_same_seed_same_bytes_any_jobs(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    gen.generate(a, TINY, jobs=1, progress=False)
    gen.generate(b, TINY, jobs=2, progress=False)
    da, db = _digest(a), _digest(b)
    assert da == db and len(da) == 3 * TINY.n + 1


def test_resume_after_kill(tmp_path):
    ref, run = tmp_path / "ref", tmp_path / "run"
    gen.generate(ref, TINY, progress=False)
    shutil.copytree(ref, run)
    (run / f"{gen.model_name(2)}.json").unlink()  # killed before the completeness marker
    (run / f"{gen.model_name(2)}.step").write_text("half-written")
    (run / f"{gen.model_name(3)}.step.abc123.tmp").write_text("stray")
    res = gen.generate(run, TINY, progress=False)
    assert res["built"] == 1
    assert _digest(run) == _digest(ref)


def test_tiny_dataset_split(tmp_path):
    cfg = gen.GenerateConfig(n=12, seed=5, small=True, cover=True, fractions=(0.5, 0.25, 0.25))
    res = gen.generate(tmp_path, cfg, jobs=2, progress=False)
    split = json.loads((tmp_path / "split.json").read_text())
    assert [len(split[k]) for k in ("train", "val", "test")] == [6, 3, 3]
    assert res["stats"]["models"] == 12 and res["stats"]["faces_max"] <= cfg.small_max_faces
    ds = Dataset(tmp_path)
    assert sorted(sum(ds.split().values(), [])) == ds.names()
    fams = {ds.meta(n).generator for n in ds.names()}
    assert fams == set(gen.FAMILIES)
    for key in ("train", "val", "test"):
        assert {ds.meta(n).kind for n in split[key]} == {"constant", "variable", "multi-wall"}


def test_stratified_split_paper_counts():
    rng = np.random.default_rng(0)
    kinds = {f"m{i:04d}": k for i, k in enumerate(rng.choice(gen.KINDS, size=1575, p=[0.263, 0.647, 0.09]))}
    split = gen.stratified_split(kinds, (0.7, 0.15, 0.15), seed=0)
    assert [len(split[k]) for k in ("train", "val", "test")] == [1102, 237, 236]
    for k in gen.KINDS:
        n_k = sum(v == k for v in kinds.values())
        n_test = sum(kinds[n] == k for n in split["test"])
        assert abs(n_test - 0.15 * n_k) <= 1


def test_near_duplicates_share_a_key_neighbourhood():
    k1 = gen.dedup_key(40, 1000.0, 500.0)
    k2 = gen.dedup_key(40, 1004.0, 501.0)
    assert any(k == k1 for k in gen._neighbours(k2))
    assert not any(k == gen.dedup_key(41, 1000.0, 500.0) for k in gen._neighbours(k1))


def test_classify_kinds():
    book = WallBook()
    a, b, c, d = book.new(2.0), book.new(2.0), book.new(2.3), book.new(1.0, 1.2, max_angle=0.05)
    assert gen.classify(book, [a, b])[0] == "constant"
    assert gen.classify(book, [a, c])[0] == "variable"
    assert gen.classify(book, [a, d])[0] == "multi-wall"
    assert gen.classify(book, [d])[0] == "variable"


def test_make_large_part():
    from midsurf_lib.synth import make_large_part

    shape, rel, meta = make_large_part(300, seed=1)
    assert 200 <= meta["n_faces"] <= 450
    assert len(rel) > 0 and rel.max() < meta["n_faces"]


def test_cli_register_parses():
    import argparse

    from midsurf_lib.cli.data import register_synth as register

    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="cmd")
    register(sub)
    args = parser.parse_args(["generate", "--out", "x", "--n", "5", "--jobs", "2", "--split", "0.5,0.25,0.25"])
    assert args.n == 5 and args.jobs == 2 and args.split == (0.5, 0.25, 0.25) and callable(args.func)
    args = parser.parse_args(["audit", "x", "--render", "2", "--out", "png"])
    assert args.render == 2 and callable(args.func)


@pytest.mark.skipif(not (SAMPLES / "split.json").exists(), reason="data/samples not generated")
def test_audit_passes_on_samples():
    rep = audit_dataset(SAMPLES, progress=False)
    assert not rep["failed"] and rep["split_ok"]
    assert len(rep["models"]) >= 12


@pytest.mark.skipif(not (SAMPLES / "split.json").exists(), reason="data/samples not generated")
def test_samples_regenerate_byte_identical(tmp_path):
    """The documented command reproduces the committed sample set exactly."""
    gen.make_samples(tmp_path)
    assert _digest(tmp_path) == _digest(SAMPLES)


def test_kind_per_index_keeps_the_drawn_kind():
    cfg = gen.GenerateConfig(small=True, kind_per_index=True)
    for index in range(3):
        kind, fam = gen._draw_kind_family(np.random.default_rng([2, index, gen.KIND_SALT]), index, cfg)
        m = gen.build_model(2, index, cfg)
        assert (m.meta.extra["kind"], m.meta.generator) == (kind, fam)
