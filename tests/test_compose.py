"""Algorithm 1: deterministic composition, order invariance, exact recovery."""

from __future__ import annotations

import random

from hypothesis import given, settings
from hypothesis import strategies as st

from midsurf_lib.compose import compose, side_labels


def test_small_cases():
    c = compose([(0, 1), (0, 2), (3, 4)])
    assert c.groups == (((0,), (1, 2)), ((3,), (4,)))
    assert c.non_bipartite == ()
    assert c.lateral_faces(6) == (5,)
    odd = compose([(0, 1), (1, 2), (2, 0), (5, 6)])
    assert odd.non_bipartite == ((0, 1, 2),)
    assert odd.groups == (((5,), (6,)),)
    assert not odd.is_valid
    assert compose([]).groups == () and compose([(3, 3)]).groups == ()
    lab = side_labels(odd, 7)
    assert lab[0].tolist() == [-2, -1] and lab[5].tolist() == [0, 0] and lab[6].tolist() == [0, 1]


def test_m_to_n_group_from_overlapping_one_to_many():
    # side A = {0, 1}, side B = {2, 3, 4}: a chain witness, not complete bipartite
    c = compose([(0, 2), (0, 3), (1, 3), (1, 4)])
    assert c.groups == (((0, 1), (2, 3, 4)),)


edges_st = st.lists(st.tuples(st.integers(0, 14), st.integers(0, 14)), max_size=40)


@settings(max_examples=200, deadline=None)
@given(edges_st, st.randoms(use_true_random=False))
def test_relabelling_and_reordering_give_the_same_groups(edges, rnd):
    base = compose(edges)
    # reorder and flip edges
    shuffled = [(b, a) if rnd.random() < 0.5 else (a, b) for a, b in edges]
    rnd.shuffle(shuffled)
    assert compose(shuffled) == base
    # relabel faces: groups map through the permutation (as sets of sets)
    perm = list(range(15))
    rnd.shuffle(perm)
    relabelled = compose([(perm[a], perm[b]) for a, b in edges])

    def as_sets(c, f=lambda x: x):
        groups = {frozenset({frozenset(map(f, a)), frozenset(map(f, b))}) for a, b in c.groups}
        bad = {frozenset(map(f, comp)) for comp in c.non_bipartite}
        return groups, bad

    assert as_sets(relabelled) == as_sets(base, lambda x: perm[x])


@st.composite
def bipartite_witness(draw):
    """Disjoint groups (A_k, B_k) and a random connected bipartite witness for each."""
    n_groups = draw(st.integers(1, 4))
    faces = list(range(40))
    draw(st.randoms(use_true_random=False)).shuffle(faces)
    groups, edges, pos = [], [], 0
    rnd = draw(st.randoms(use_true_random=False))
    for _ in range(n_groups):
        m, n = draw(st.integers(1, 4)), draw(st.integers(1, 4))
        a, b = faces[pos : pos + m], faces[pos + m : pos + m + n]
        pos += m + n
        # random spanning tree of the bipartite graph K_{m,n}, then extra cross edges
        nodes = [("a", x) for x in a] + [("b", y) for y in b]
        rnd.shuffle(nodes)
        tree_in = [nodes[0]]
        rest = nodes[1:]
        while rest:
            for k, node in enumerate(rest):
                partners = [t for t in tree_in if t[0] != node[0]]
                if partners:
                    other = rnd.choice(partners)
                    edges.append((node[1], other[1]))
                    tree_in.append(rest.pop(k))
                    break
        for _ in range(draw(st.integers(0, 3))):
            edges.append((rnd.choice(a), rnd.choice(b)))
        groups.append((tuple(sorted(a)), tuple(sorted(b))))
    return groups, edges


@settings(max_examples=200, deadline=None)
@given(bipartite_witness())
def test_exact_recovery_from_connected_bipartite_witness(case):
    groups, edges = case
    c = compose(edges)
    expected = sorted(((a, b) if a[0] < b[0] else (b, a)) for a, b in groups)
    assert list(c.groups) == expected
    assert c.non_bipartite == ()


def test_traversal_order_does_not_matter_on_a_large_random_graph():
    rnd = random.Random(0)
    edges = [(rnd.randrange(200), rnd.randrange(200)) for _ in range(300)]
    ref = compose(edges)
    for _ in range(5):
        rnd.shuffle(edges)
        assert compose(edges) == ref
