"""MidSurf format: relation parsing and validation, writer atomicity, splits, statistics."""

from __future__ import annotations

import json

import numpy as np
import pytest

from midsurf_lib.dataset import (
    Dataset,
    ModelMeta,
    dataset_stats,
    format_stats_table,
    parse_relations,
    read_relations,
    write_relations,
    write_sample,
    write_split,
)
from midsurf_lib.errors import MidSurfError


def test_parse_tolerates_separators_and_comments():
    text = "3 7\n(1, 2)\n4,5\n\n# a comment\n 8\t9  # trailing\n(10 11)\n"
    rel = parse_relations(text)
    assert rel.tolist() == [[3, 7], [1, 2], [4, 5], [8, 9], [10, 11]]


def test_one_based():
    assert parse_relations("1 2\n3 4\n", one_based=True).tolist() == [[0, 1], [2, 3]]
    with pytest.raises(MidSurfError, match=r"f\.txt:2: face id 0 is not a valid 1-based id"):
        parse_relations("1 2\n0 4\n", "f.txt", one_based=True)


@pytest.mark.parametrize(
    "text, message",
    [
        ("1 2\n3\n", r"f\.txt:2: expected two face ids"),
        ("1 2\n3 4 5\n", r"f\.txt:2: expected two face ids"),
        ("1 x\n", r"f\.txt:1: expected two face ids"),
        ("1 2\n4 4\n", r"f\.txt:2: self pair"),
        ("1 2\n3 4\n2 1\n", r"f\.txt:3: duplicate relation \(1, 2\) \(first on line 1\)"),
        ("1 2\n3 12\n", r"f\.txt:2: face id 12 out of range \(model has 10 faces\)"),
        ("-1 2\n", r"f\.txt:1: face id -1"),
    ],
)
def test_parse_errors_name_file_and_line(text, message):
    with pytest.raises(MidSurfError, match=message):
        parse_relations(text, "f.txt", n_faces=10)


def test_write_read_round_trip(tmp_path):
    rel = np.array([[5, 2], [0, 1], [3, 9]])
    p = write_relations(tmp_path / "m.txt", rel)
    assert read_relations(p).tolist() == [[0, 1], [2, 5], [3, 9]]
    p1 = write_relations(tmp_path / "m1.txt", rel, one_based=True)
    assert read_relations(p1, one_based=True).tolist() == [[0, 1], [2, 5], [3, 9]]
    assert not list(tmp_path.glob("*.tmp"))


def _toy_dataset(cq, root):
    plate = cq.Workplane().box(50, 30, 2)
    # box faces in canonical order: 0 -X, 1 +X, 2 -Y, 3 +Y, 4 -Z, 5 +Z
    write_sample(root, "plate_a", plate, [(4, 5)], ModelMeta("constant", generator="test", thicknesses=(2.0,), n_faces=6))
    write_sample(root, "plate_b", cq.Workplane().box(40, 30, 3), [(4, 5)], ModelMeta("variable", multi_wall=False, n_faces=6))
    write_sample(root, "plate_c", cq.Workplane().box(40, 20, 1), [(5, 4)], ModelMeta("variable", multi_wall=True, n_faces=6))
    write_split(root, {"train": ["plate_a"], "val": ["plate_b"], "test": ["plate_c"]})


def test_dataset_round_trip_and_stats(cq, tmp_path):
    _toy_dataset(cq, tmp_path)
    ds = Dataset(tmp_path)
    assert ds.names() == ["plate_a", "plate_b", "plate_c"]
    assert ds.split()["test"] == ["plate_c"]
    s = ds.sample("plate_a")
    model = s.load_model()
    assert model.n_faces == 6
    # the labelled faces are the two big faces and they oppose across the 2 mm wall
    i, j = s.relations[0]
    assert model.area[i] == pytest.approx(1500) and model.area[j] == pytest.approx(1500)
    assert abs(model.centroid[i, 2] - model.centroid[j, 2]) == pytest.approx(2.0)
    assert s.reference().groups == (((4,), (5,)),)
    assert ds.sample("plate_c").meta.kind == "multi-wall"
    stats = dataset_stats(tmp_path)
    assert stats["models"] == 3 and stats["faces_mean"] == 6 and stats["relations_total"] == 3
    assert stats["constant"] == 1 and stats["variable"] == 2 and stats["multi_wall"] == 1
    assert stats["split"] == {"train": 1, "val": 1, "test": 1}
    table = format_stats_table(stats)
    assert "| Total models" in table and "1 / 1 / 1" in table and "33.3%" in table
    assert dataset_stats(tmp_path, n_faces_from_step=True)["faces_total"] == 18


def test_incomplete_model_is_not_listed(cq, tmp_path):
    _toy_dataset(cq, tmp_path)
    (tmp_path / "plate_b.json").unlink()  # as if killed before the JSON was written
    (tmp_path / "plate_x.step.abc.tmp").write_text("partial")
    assert Dataset(tmp_path).names() == ["plate_a", "plate_c"]
    with pytest.raises(MidSurfError, match="split 'val' names missing models"):
        Dataset(tmp_path).split()


def test_bad_metadata_and_split(cq, tmp_path):
    _toy_dataset(cq, tmp_path)
    (tmp_path / "plate_a.json").write_text("{not json")
    with pytest.raises(MidSurfError, match="plate_a.json: invalid JSON"):
        Dataset(tmp_path).sample("plate_a")
    (tmp_path / "plate_a.json").write_text(json.dumps({"category": "thick"}))
    with pytest.raises(MidSurfError, match="category must be one of"):
        Dataset(tmp_path).sample("plate_a")
    write_split(tmp_path, {"train": ["plate_b"], "val": ["plate_b"]})
    with pytest.raises(MidSurfError, match="both 'train' and 'val'"):
        Dataset(tmp_path).split()
    with pytest.raises(MidSurfError, match="multi_wall models are a subset"):
        ModelMeta("constant", multi_wall=True)
    with pytest.raises(MidSurfError, match="not found"):
        Dataset(tmp_path / "nope")


def test_relation_ids_checked_against_model(cq, tmp_path):
    write_sample(tmp_path, "m", cq.Workplane().box(10, 10, 1), [(4, 9)], ModelMeta("constant"))
    with pytest.raises(MidSurfError, match="face id 9 out of range"):
        Dataset(tmp_path).sample("m").load_model()
