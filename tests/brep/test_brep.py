"""B-Rep layer: canonical ids, normals, adjacency, bad inputs, real parts."""

from __future__ import annotations

import numpy as np
import pytest

from midsurf_lib.brep import (
    CONVEXITY,
    SampleConfig,
    face_map,
    iter_step_solids,
    load_step,
    model_from_shape,
    save_step,
)
from midsurf_lib.errors import MidSurfError, MidSurfWarning

from conftest import real_step_files


def _signature(model):
    """Per-face geometry that identifies faces independently of their ids."""
    return np.concatenate([model.area[:, None], model.centroid], axis=1)


@pytest.mark.parametrize("name", ["plate", "shelled_box", "filleted_housing", "plate_with_holes", "tube", "l_bracket"])
def test_ids_survive_step_round_trip(parts, tmp_path, name):
    m0 = model_from_shape(parts[name], name)
    path = save_step(parts[name], tmp_path / f"{name}.step")
    m1 = load_step(path)
    m2 = load_step(path)
    assert m1.n_faces == m0.n_faces > 0
    np.testing.assert_allclose(_signature(m1), _signature(m0), rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(_signature(m1), _signature(m2))
    np.testing.assert_array_equal(m1.adj_edges, m0.adj_edges)
    # writing the read-back shape again keeps the order too (STEP -> STEP)
    m3 = load_step(save_step(m1.shape, tmp_path / f"{name}_again.step"))
    np.testing.assert_allclose(_signature(m3), _signature(m1), rtol=1e-6, atol=1e-6)


def test_canonical_order_is_explorer_first_occurrence(parts):
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer

    shape = parts["filleted_housing"].val().wrapped
    seen = []
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        f = exp.Current()
        if not any(f.IsSame(g) for g in seen):
            seen.append(f)
        exp.Next()
    fmap = face_map(shape)
    assert fmap.Extent() == len(seen)
    assert all(fmap.FindKey(i + 1).IsSame(f) for i, f in enumerate(seen))


def test_deterministic_step_bytes(parts, tmp_path):
    a = save_step(parts["shelled_box"], tmp_path / "a" / "part.step").read_bytes()
    b = save_step(parts["shelled_box"], tmp_path / "b" / "part.step").read_bytes()
    assert a == b


@pytest.mark.parametrize("name", ["shelled_box", "filleted_housing", "plate_with_holes", "tube"])
def test_normals_point_outward(parts, name):
    from OCP.BRepClass3d import BRepClass3d_SolidClassifier
    from OCP.gp import gp_Pnt
    from OCP.TopAbs import TopAbs_IN, TopAbs_OUT

    m = model_from_shape(parts[name], name)
    clf = BRepClass3d_SolidClassifier(m.shape)
    eps = 0.3  # well below the 2 mm walls
    checked = 0
    for i in range(m.n_faces):
        for p, n in zip(m.sample_points[i][::4], m.sample_normals[i][::4]):
            np.testing.assert_allclose(np.linalg.norm(n), 1.0, atol=1e-9)
            clf.Perform(gp_Pnt(*(p + eps * n)), 1e-7)
            assert clf.State() == TopAbs_OUT
            clf.Perform(gp_Pnt(*(p - eps * n)), 1e-7)
            assert clf.State() == TopAbs_IN
            checked += 1
        pts, nrm = m.uv_points[i][m.uv_mask[i]], m.uv_normals[i][m.uv_mask[i]]
        for p, n in zip(pts[::7], nrm[::7]):
            clf.Perform(gp_Pnt(*(p + eps * n)), 1e-7)
            assert clf.State() != TopAbs_IN
    assert checked > 0


def test_triangles_wound_outward(parts):
    m = model_from_shape(parts["shelled_box"])
    v, t = m.tri_vertices, m.tri_faces
    signed = np.einsum("ij,ij->i", v[t[:, 0]], np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]))
    assert signed.sum() / 6.0 == pytest.approx(m.volume, rel=1e-6)


def test_box_adjacency(cq):
    m = model_from_shape(cq.Workplane().box(30, 20, 10))
    assert m.n_faces == 6 and len(m.adj_edges) == 12
    assert np.all(np.bincount(m.adj_edges.ravel(), minlength=6) == 4)
    assert np.all(m.adj_convexity == CONVEXITY["convex"])
    np.testing.assert_allclose(m.adj_dihedral, np.pi / 2, atol=1e-6)
    assert not m.self_adjacent.any()


def test_shelled_box_has_concave_edges_inside(parts):
    m = model_from_shape(parts["shelled_box"])
    # 5 outer + 5 inner walls + 1 rim face; 8 inner edges are concave
    assert m.n_faces == 11
    concave = m.adj_edges[m.adj_convexity == CONVEXITY["concave"]]
    assert len(concave) == 8
    # concave edges join faces whose centroids lie strictly inside the outer box
    lo, hi = m.bounds
    inner = {i for i in range(m.n_faces) if np.all(m.bbox[i, 0] > lo + 1) or np.all(m.bbox[i, 1] < hi - 1)}
    assert set(concave.ravel()) <= inner | set(np.flatnonzero(m.centroid[:, 2] > hi[2] - 1e-6))


def test_smooth_edges_and_seams(parts):
    m = model_from_shape(parts["filleted_housing"])
    assert (m.adj_convexity == CONVEXITY["smooth"]).sum() >= 8  # fillet tangency
    t = model_from_shape(parts["tube"])
    cylinders = np.flatnonzero(t.surface_type == 1)
    assert len(cylinders) == 2 and t.self_adjacent[cylinders].all()
    assert all(i != j for i, j in t.adj_edges)


def test_model_is_immutable(parts):
    m = model_from_shape(parts["plate"])
    with pytest.raises(ValueError):
        m.area[0] = 1.0
    with pytest.raises(Exception):
        m.diag = 3.0
    with pytest.raises(MidSurfError, match="out of range"):
        m.check_face_id(m.n_faces)


# ---------------------------------------------------------------------------- bad input


def test_missing_file(tmp_path):
    with pytest.raises(MidSurfError, match="not found"):
        load_step(tmp_path / "nope.step")


def test_not_a_step_file(tmp_path):
    p = tmp_path / "x.step"
    p.write_text("solid cube\nfacet normal 0 0 1\n")
    with pytest.raises(MidSurfError, match="not a STEP file"):
        load_step(p)
    empty = tmp_path / "empty.step"
    empty.write_bytes(b"")
    with pytest.raises(MidSurfError, match="empty"):
        load_step(empty)


def test_corrupt_step(parts, tmp_path):
    good = save_step(parts["shelled_box"], tmp_path / "good.step").read_text()
    for k, text in enumerate([good[: len(good) // 3], good.replace("ENDSEC;", "", 2), good.replace("DATA;", "DATA;\n#1=GARBAGE((((;")]):
        p = tmp_path / f"bad{k}.step"
        p.write_text(text)
        with pytest.raises(MidSurfError, match=str(p.name)):
            load_step(p)


def test_surface_model_is_rejected(cq, parts, tmp_path):
    face = parts["plate"].faces(">Z").val()
    p = save_step(face.wrapped, tmp_path / "face.step")
    with pytest.raises(MidSurfError, match="no solid"):
        load_step(p)
    open_shell = cq.Shell.makeShell(parts["shelled_box"].faces("not <Z").vals())  # no bottom: a shell with a hole
    p = save_step(open_shell.wrapped, tmp_path / "open_shell.step")
    with pytest.raises(MidSurfError, match="no solid.*not all closed"):
        load_step(p)
    # a closed shell bounds a solid: it is loaded as one, with a warning (issue 32)
    shell = parts["shelled_box"].shells().val()
    p = save_step(shell.wrapped, tmp_path / "shell.step")
    with pytest.warns(MidSurfWarning, match="only 1 closed shell"):
        m = load_step(p)
    assert m.n_faces == len(parts["shelled_box"].faces().vals())
    assert m.volume == pytest.approx(parts["shelled_box"].val().Volume(), rel=1e-9)


def test_several_solids(cq, tmp_path):
    a = cq.Workplane().box(10, 10, 2)
    b = cq.Workplane().box(10, 10, 2).translate((30, 0, 0))
    comp = cq.Compound.makeCompound([a.val(), b.val()])
    p = save_step(comp.wrapped, tmp_path / "two.step")
    with pytest.raises(MidSurfError, match="2 solids"):
        load_step(p)
    assert load_step(p, solid_index=1).n_faces == 6
    with pytest.raises(MidSurfError, match="out of range"):
        load_step(p, solid_index=2)
    assert [m.name for m in iter_step_solids(p)] == ["two#0", "two#1"]


def test_open_shell(cq):
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Shell, TopoDS_Solid

    faces = cq.Workplane().box(10, 10, 10).faces().vals()[:-1]  # drop one face
    builder = BRep_Builder()
    shell = TopoDS_Shell()
    builder.MakeShell(shell)
    for f in faces:
        builder.Add(shell, f.wrapped)
    solid = TopoDS_Solid()
    builder.MakeSolid(solid)
    builder.Add(solid, shell)
    with pytest.raises(MidSurfError, match="open shell"):
        model_from_shape(solid, "open")


def test_empty_model(tmp_path):
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound

    comp = TopoDS_Compound()
    BRep_Builder().MakeCompound(comp)
    p = tmp_path / "empty_model.step"
    try:
        save_step(comp, p)
    except MidSurfError:
        pytest.skip("OCCT refuses to write an empty compound")
    with pytest.raises(MidSurfError, match="empty_model.step"):
        load_step(p)


def test_degenerate_face(cq):
    sliver = cq.Workplane().box(10, 10, 0.001)
    with pytest.raises(MidSurfError, match="degenerate face"):
        model_from_shape(sliver, "sliver", config=SampleConfig(min_face_area=1e-3))


# ------------------------------------------------------------------------- real parts


@pytest.mark.realdata
@pytest.mark.parametrize("path", real_step_files(), ids=lambda p: p.stem)
def test_real_parts_load(path):
    m = load_step(path)
    assert m.n_faces >= 3
    assert np.isfinite(m.sample_points).all() and np.isfinite(m.sample_normals).all()
    assert set(np.unique(m.tri_face_id)) == set(range(m.n_faces))
    assert m.volume > 0 and len(m.adj_edges) >= m.n_faces - 1


def test_realdata_folder_or_skip():
    if not real_step_files():
        pytest.skip("../shared/realdata absent")
    assert len(real_step_files()) == 20
