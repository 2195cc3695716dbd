import numpy as np
import pytest

from momtsp_env import TABLE_III, tsplib_instance
from momtsp_env.tsplib import TSPLIBError, classical_mds, load_tour, load_tsplib, scale_to_unit_square, tour_length

OPTIMA = {"ulysses22": 7013, "att48": 10628, "berlin52": 7542, "eil76": 538, "pr76": 108159}


def test_all_table_iii_instances_load(tsplib_dir):
    for spec in TABLE_III:
        stem, agents = spec.rsplit("-A", 1)
        inst = tsplib_instance(spec, tsplib_dir)
        problem = load_tsplib(tsplib_dir / f"{stem}.tsp")
        assert inst.n == problem.dimension - 1 and inst.n_agents == int(agents) and inst.name == spec
        assert inst.coords.min() == 0.0 and inst.coords.max() == 1.0
        np.testing.assert_array_equal(inst.coords.min(axis=0), [0, 0])
        np.testing.assert_array_equal(inst.coords.max(axis=0), [1, 1])
        d = problem.distance_matrix()
        assert d.shape == (problem.dimension,) * 2 and np.array_equal(d, d.T) and np.all(np.diag(d) == 0)


def test_opt_tours_give_published_optima(tsplib_dir):
    for stem, optimum in OPTIMA.items():
        problem = load_tsplib(tsplib_dir / f"{stem}.tsp")
        assert tour_length(problem, load_tour(tsplib_dir / f"{stem}.opt.tour")) == optimum


def test_depot_is_node_one(tsplib_dir):
    problem = load_tsplib(tsplib_dir / "berlin52.tsp")
    inst = problem.to_instance(4)
    scaled = scale_to_unit_square(problem.coords)
    np.testing.assert_array_equal(inst.coords[0], scaled[0])
    assert problem.coords[0].tolist() == [565.0, 575.0]


def test_uniform_scaling_keeps_aspect_ratio(tsplib_dir):
    inst = tsplib_instance("berlin52-A2", tsplib_dir, scaling="uniform")
    raw = load_tsplib(tsplib_dir / "berlin52.tsp").coords
    ratio = inst.dist[1:, 0] / np.hypot(*(raw[1:] - raw[0]).T)
    np.testing.assert_allclose(ratio, ratio[0])
    assert inst.coords.max() == 1.0
    with pytest.raises(ValueError, match="scaling must be"):
        tsplib_instance("berlin52-A2", tsplib_dir, scaling="log")


def test_explicit_formats_agree_with_full_matrix(tsplib_dir, tmp_path):
    problem = load_tsplib(tsplib_dir / "gr21.tsp")  # LOWER_DIAG_ROW
    d = problem.distance_matrix().astype(int)
    m = d.shape[0]
    variants = {
        "FULL_MATRIX": [d[i, j] for i in range(m) for j in range(m)],
        "UPPER_ROW": [d[i, j] for i in range(m) for j in range(i + 1, m)],
        "LOWER_ROW": [d[i, j] for i in range(m) for j in range(i)],
        "UPPER_DIAG_ROW": [d[i, j] for i in range(m) for j in range(i, m)],
    }
    for fmt, values in variants.items():
        path = tmp_path / f"{fmt}.tsp"
        body = "\n".join(" ".join(map(str, values[k : k + 17])) for k in range(0, len(values), 17))
        path.write_text(
            f"NAME: x\nTYPE: TSP\nDIMENSION: {m}\nEDGE_WEIGHT_TYPE: EXPLICIT\nEDGE_WEIGHT_FORMAT: {fmt}\n"
            f"EDGE_WEIGHT_SECTION\n{body}\nEOF\n"
        )
        assert np.array_equal(load_tsplib(path).distance_matrix(), d), fmt


def test_mds_recovers_euclidean_geometry():
    rng = np.random.default_rng(0)
    pts = rng.random((15, 2)) * 10
    d = np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1))
    emb = classical_mds(d)
    d2 = np.hypot(*(emb[:, None] - emb[None]).transpose(2, 0, 1))
    # the embedding lies on a grid of 1e-9 of the largest distance: distances within sqrt(2) grid steps
    np.testing.assert_allclose(d2, d, atol=1.5e-9 * d.max())


def test_mds_is_the_same_when_eigh_differs_in_its_last_bits(monkeypatch):
    """Another CPU's LAPACK gives eigenvectors that differ by about 1e-15: the coordinates (and so
    the instance and its cache key) must not."""
    rng = np.random.default_rng(1)
    pts = rng.random((58, 2)) * 1000
    d = np.rint(np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1)))
    exact = classical_mds(d)
    eigh = np.linalg.eigh

    def noisy(a):
        values, vectors = eigh(a)
        return values * (1 + 1e-15 * rng.standard_normal(values.shape)), vectors * (
            1 + 1e-15 * rng.standard_normal(vectors.shape)
        )

    monkeypatch.setattr(np.linalg, "eigh", noisy)
    for _ in range(5):
        assert classical_mds(d).tobytes() == exact.tobytes()


def test_explicit_instance_embeds_by_mds(tsplib_dir):
    # swiss42's road distances are nearly planar: the MDS embedding (uniformly scaled, so that
    # only the embedding and not the per-axis stretch is measured) keeps them almost exactly
    inst = tsplib_instance("swiss42-A2", tsplib_dir, scaling="uniform")
    problem = load_tsplib(tsplib_dir / "swiss42.tsp")
    d = problem.distance_matrix()[np.triu_indices(42, 1)]
    e = inst.dist[np.triu_indices(42, 1)]
    assert np.corrcoef(d, e)[0, 1] > 0.999


BASE = "NAME: bad\nTYPE: TSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: EUC_2D\nNODE_COORD_SECTION\n"


@pytest.mark.parametrize(
    "text, match",
    [
        (BASE + "1 0 0\n2 1 1\nEOF\n", r"bad.tsp:7: NODE_COORD_SECTION has 2 lines, DIMENSION says 3"),
        (BASE + "1 0 0\n2 1 x\n3 2 2\nEOF\n", r"bad.tsp:7: a node line is 'id x y' with numbers"),
        (BASE + "1 0 0\n2 1 1\n2 2 2\nEOF\n", r"bad.tsp:8: node id 2 appears twice"),
        (BASE + "1 0 0\n2 1 1\n9 2 2\nEOF\n", r"bad.tsp:8: node id 9 outside 1..3"),
        (BASE + "1 0 0\n2 1 1 5\n3 2 2\nEOF\n", r"bad.tsp:7: a 2-D node line is 'id x y'"),
        (BASE.replace("DIMENSION: 3\n", ""), "header field DIMENSION is missing"),
        (BASE.replace("DIMENSION: 3", "DIMENSION: three"), r"bad.tsp:3: DIMENSION must be an integer"),
        (BASE.replace("TYPE: TSP", "TYPE: ATSP"), r"bad.tsp:2: TYPE ATSP is not supported"),
        (BASE.replace("EUC_2D", "EUC_3D"), r"bad.tsp:4: EDGE_WEIGHT_TYPE EUC_3D is not supported"),
        (
            "NAME: bad\nTYPE: TSP\nDIMENSION: 3\nEDGE_WEIGHT_TYPE: EXPLICIT\nEDGE_WEIGHT_FORMAT: UPPER_ROW\n"
            "EDGE_WEIGHT_SECTION\n1 2\nEOF\n",
            r"bad.tsp:7: EDGE_WEIGHT_SECTION has 2 numbers, UPPER_ROW of dimension 3 needs 3",
        ),
        (
            "NAME: bad\nTYPE: TSP\nDIMENSION: 2\nEDGE_WEIGHT_TYPE: EXPLICIT\nEDGE_WEIGHT_FORMAT: FULL_MATRIX\n"
            "EDGE_WEIGHT_SECTION\n0 1\n2 0\nEOF\n",
            r"bad.tsp:7: matrix is not symmetric: w\[1,2\]=1 but w\[2,1\]=2",
        ),
        (
            "NAME: bad\nTYPE: TSP\nDIMENSION: 2\nEDGE_WEIGHT_TYPE: EXPLICIT\nEDGE_WEIGHT_FORMAT: FULL_MATRIX\n"
            "EDGE_WEIGHT_SECTION\n0 1\n1 x\nEOF\n",
            r"bad.tsp:8: expected a number, got 'x'",
        ),
        (
            "NAME: bad\nTYPE: TSP\nDIMENSION: 2\nEDGE_WEIGHT_TYPE: EXPLICIT\nEDGE_WEIGHT_FORMAT: FUNCTION\n",
            r"bad.tsp:5: EDGE_WEIGHT_FORMAT FUNCTION is not supported",
        ),
        ("hello world\n", r"bad.tsp:1: expected 'KEY : VALUE' in the header"),
    ],
)
def test_malformed_files_name_file_line_and_problem(tmp_path, text, match):
    path = tmp_path / "bad.tsp"
    path.write_text(text)
    with pytest.raises(TSPLIBError, match=match):
        load_tsplib(path)


def test_bad_tour_and_names(tmp_path):
    path = tmp_path / "t.tour"
    path.write_text("NAME: t\nTYPE: TOUR\nDIMENSION: 3\nTOUR_SECTION\n1\n3\n3\n-1\nEOF\n")
    with pytest.raises(TSPLIBError, match="not a permutation of 1..3"):
        load_tour(path)
    with pytest.raises(ValueError, match="named '<name>-A<agents>'"):
        tsplib_instance("berlin52", tmp_path)
    with pytest.raises(FileNotFoundError, match="no TSPLIB file"):
        tsplib_instance("nothere-A2", tmp_path)
