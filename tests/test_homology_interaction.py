"""The interaction (flag) complex of a contact network and its diagrams, against GUDHI."""

import gudhi
import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.homology import (
    interaction_complex,
    interaction_pairs,
    snapshot_interaction_complex,
)
from forcetopo.io import Snapshot


def gudhi_diagrams(c, lowest=0.0):
    """GUDHI's SimplexTree persistence of the same complex filtered by ``-value``, in the
    superlevel orientation; essential classes die at ``lowest``; zero persistence dropped."""
    st = gudhi.SimplexTree()
    for v in range(c.n_vertices):
        if np.isfinite(c.vertex_values[v]):
            st.insert([v], -c.vertex_values[v])
    for (a, b), f in zip(c.edges, c.edge_values):
        st.insert([int(a), int(b)], -f)
    for t, f in zip(c.triangles, c.triangle_values):
        st.insert([int(x) for x in t], -f)
    st.persistence(homology_coeff_field=2, min_persistence=0, persistence_dim_max=True)
    out = []
    for dim in (0, 1):
        d = -np.asarray(st.persistence_intervals_in_dimension(dim), dtype=float).reshape(-1, 2)
        d[np.isneginf(d[:, 1]), 1] = lowest
        d = d[d[:, 0] > d[:, 1]]
        out.append(d[np.lexsort((-d[:, 1], -d[:, 0]))])
    return out


def gudhi_flag_triangles(edges, n):
    """Triangles of the flag complex from GUDHI's expansion (an independent clique finder)."""
    st = gudhi.SimplexTree()
    for v in range(n):
        st.insert([v])
    for a, b in edges:
        st.insert([int(a), int(b)])
    st.expansion(2)
    return sorted(tuple(s) for s, _ in st.get_skeleton(2) if len(s) == 3)


def random_graph(rng):
    n = int(rng.integers(1, 40))
    kind = rng.integers(3)
    if kind == 0:  # dense random graph: many triangles, cliques of 4 and more
        p = rng.uniform(0.05, 0.7)
        allp = np.array([(i, j) for i in range(n) for j in range(i + 1, n)]).reshape(-1, 2)
        edges = allp[rng.random(len(allp)) < p]
    else:  # a jittered triangular lattice thinned like a disk packing (Z about 4)
        side = int(rng.integers(2, 8))
        n = side * side
        idx = np.arange(n).reshape(side, side)
        edges = np.concatenate([np.c_[idx[:, :-1].ravel(), idx[:, 1:].ravel()],
                                np.c_[idx[:-1, :].ravel(), idx[1:, :].ravel()],
                                np.c_[idx[:-1, :-1].ravel(), idx[1:, 1:].ravel()]])
        edges = edges[rng.random(len(edges)) < rng.uniform(0.4, 1.0)]
    if rng.random() < 0.3:  # ties
        forces = rng.integers(1, 4, len(edges)).astype(float)
    else:
        forces = rng.exponential(1.0, len(edges)) + 1e-6
    if len(edges) and rng.random() < 0.5:
        edges = edges[:, ::-1]  # either order
    perm = rng.permutation(len(edges))
    return edges[perm], forces[perm], n


def test_diagrams_match_gudhi_on_random_networks():
    rng = np.random.default_rng(2718)
    for _ in range(600):
        edges, forces, n = random_graph(rng)
        normalize = "mean" if rng.random() < 0.5 else "none"
        c = interaction_complex(edges, forces, n, normalize=normalize)
        lowest = 0.0 if rng.random() < 0.7 else float(c.edge_values.min(initial=1.0)) * 0.5
        pairs = interaction_pairs(c, lowest=lowest)
        ref0, ref1 = gudhi_diagrams(c, lowest)
        np.testing.assert_allclose(pairs.components, ref0, rtol=0, atol=1e-12)
        np.testing.assert_allclose(pairs.holes, ref1, rtol=0, atol=1e-12)


def test_triangles_are_the_flag_complex():
    rng = np.random.default_rng(7)
    for _ in range(200):
        edges, forces, n = random_graph(rng)
        c = interaction_complex(edges, forces, n)
        assert sorted(map(tuple, c.triangles.tolist())) == gudhi_flag_triangles(edges, n)
        # the triangle's edges are its three sides, its value the weakest
        for (a, b, cc), (e1, e2, e3), v in zip(c.triangles, c.triangle_edges,
                                               c.triangle_values):
            assert c.edges[e1].tolist() == [a, b]
            assert c.edges[e2].tolist() == [a, cc]
            assert c.edges[e3].tolist() == [b, cc]
            assert v == min(c.edge_values[[e1, e2, e3]])


def test_conventions_by_hand():
    # a square 0-1-2-3 with forces 4, 3, 2, 1 (mean 2.5) and a pendant edge 3-4 at 5
    edges = [(0, 1), (1, 2), (2, 3), (3, 0), (3, 4)]
    c = interaction_complex(edges, [4.0, 3.0, 2.0, 1.0, 5.0], 6, normalize="none")
    assert np.isnan(c.vertex_values[5])  # no contact: not in the complex
    np.testing.assert_array_equal(c.vertex_values[:5], [4, 4, 3, 5, 5])
    p = interaction_pairs(c)
    # components born at 5 (3-4) and 4 (0-1); they merge at 2 (edge 2-3): (4, 2); the
    # essential one dies at the lowest level 0. The square closes at 1 and is never filled.
    assert p.components.tolist() == [[5.0, 0.0], [4.0, 2.0]]
    assert p.holes.tolist() == [[1.0, 0.0]]
    # filling the square's diagonal 0-2 at 0.5 makes two triangles: the loop born at 1 dies
    # at 0.5 (the second triangle), the one closed by the diagonal is filled at once
    c = interaction_complex(edges + [(0, 2)], [4.0, 3.0, 2.0, 1.0, 5.0, 0.5], 5,
                            normalize="none")
    assert c.triangles.tolist() == [[0, 1, 2], [0, 2, 3]]
    assert interaction_pairs(c).holes.tolist() == [[1.0, 0.5]]
    # normalisation by the mean contact force
    c = interaction_complex(edges, [4.0, 3.0, 2.0, 1.0, 5.0], 5)
    assert c.normalization == 3.0
    np.testing.assert_allclose(c.edge_values, np.array([4, 1, 3, 2, 5]) / 3.0)


def test_empty_and_degenerate():
    p = interaction_pairs(interaction_complex(np.zeros((0, 2), int), [], 4))
    assert p.components.shape == (0, 2) and p.holes.shape == (0, 2)
    p = interaction_pairs(interaction_complex([(0, 1)], [2.0], 2))
    assert p.components.tolist() == [[1.0, 0.0]]  # f̄ = 1, dies at the lowest level
    p = interaction_pairs(interaction_complex([(0, 1), (1, 2), (0, 2)], [1.0, 1.0, 1.0], 3))
    assert p.components.tolist() == [[1.0, 0.0]] and p.holes.shape == (0, 2)


@pytest.mark.parametrize("args, match", [
    (([(0, 0)], [1.0], 2), "itself"),
    (([(0, 2)], [1.0], 2), "index disks"),
    (([(0, 1), (1, 0)], [1.0, 2.0], 2), "twice"),
    (([(0, 1)], [0.0], 2), "> 0"),
    (([(0, 1)], [np.nan], 2), "finite"),
    (([(0, 1)], [1.0, 2.0], 2), "one force per contact"),
    (([0, 1], [1.0], 2), r"\(M, 2\)"),
])
def test_bad_input_is_one_line(args, match):
    with pytest.raises(InputError, match=match):
        interaction_complex(*args)


def test_lowest_above_a_value_is_refused():
    c = interaction_complex([(0, 1), (1, 2)], [1.0, 3.0], 3)
    with pytest.raises(InputError, match="lowest"):
        interaction_pairs(c, lowest=0.9)


def _snapshot(n, contacts, fn):
    z = np.zeros(n)
    return Snapshot(rho=0.8, step=0, time=0.0, positions=np.zeros((n, 2)), radii=np.full(n, .5),
                    velocities=np.zeros((n, 2)), angular_velocities=z, force=z.copy(),
                    force_instant=z.copy(), contacts=np.asarray(contacts, dtype=np.int64),
                    contact_normal_force=np.asarray(fn, dtype=float),
                    contact_tangential_force=np.zeros(len(fn)),
                    wall_positions=np.full(4, np.nan))


def test_snapshot_complex_keeps_repulsive_disk_contacts():
    snap = _snapshot(4, [(0, 1), (1, 2), (2, 0), (2, -1), (2, 3)], [1.0, 2.0, 3.0, 9.0, -1.0])
    c = snapshot_interaction_complex(snap)
    assert c.edges.tolist() == [[0, 1], [0, 2], [1, 2]]  # wall row and pulling row left out
    assert c.normalization == 2.0
    assert c.triangles.tolist() == [[0, 1, 2]]
