import numpy as np
import pytest

from momtsp_env import Instance, dataset, generate_dataset, load_dataset, save_dataset, uniform
from momtsp_env.datasets import STANDARD_DATASETS


def test_instance_holds_coords_and_euclidean_distances():
    coords = np.array([[0.0, 0.0], [3.0, 4.0], [0.0, 1.0]])
    inst = Instance(coords, 2, name="tiny")
    assert inst.n == 2 and inst.n_agents == 2 and inst.name == "tiny"
    assert inst.dist[0, 1] == 5.0 and inst.dist[1, 2] == pytest.approx(np.hypot(3, 3))
    assert np.array_equal(inst.dist, inst.dist.T)
    with pytest.raises(ValueError):
        inst.coords[0, 0] = 1.0  # read-only
    with pytest.raises(AttributeError):
        inst.n_agents = 3


@pytest.mark.parametrize(
    "coords, agents, match",
    [
        (np.zeros((3, 3)), 1, r"shape \(n\+1, 2\), got shape \(3, 3\)"),
        (np.zeros(4), 1, r"shape \(n\+1, 2\)"),
        (np.zeros((1, 2)), 1, "n >= 1.*n=0"),
        (np.array([[0, 0], [np.nan, 1.0]]), 1, r"finite, row 1 is \[nan, 1.0\]"),
        (np.array([[0, 0], [np.inf, 1.0]]), 1, "finite, row 1"),
        (np.zeros((3, 2)), 0, "n_agents must be >= 1, got 0"),
        (np.zeros((3, 2)), 1.5, "n_agents must be an integer, got 1.5"),
        ([["a", "b"], [1, 2]], 1, "coords must be numeric"),
    ],
)
def test_instance_rejects_bad_input(coords, agents, match):
    with pytest.raises(ValueError, match=match):
        Instance(coords, agents)


def test_instance_rejects_bad_distance_matrix():
    coords = np.zeros((3, 2))
    good = np.array([[0, 1, 2], [1, 0, 3], [2, 3, 0]], dtype=float)
    assert Instance(coords, 1, dist=good).dist[1, 2] == 3
    with pytest.raises(ValueError, match=r"shape \(3, 3\)"):
        Instance(coords, 1, dist=np.zeros((2, 2)))
    asym = good.copy()
    asym[0, 1] = 5
    with pytest.raises(ValueError, match="symmetric"):
        Instance(coords, 1, dist=asym)
    neg = good.copy()
    neg[0, 1] = neg[1, 0] = -1
    with pytest.raises(ValueError, match="non-negative"):
        Instance(coords, 1, dist=neg)
    diag = good.copy()
    diag[2, 2] = 1
    with pytest.raises(ValueError, match="zero diagonal"):
        Instance(coords, 1, dist=diag)


def test_uniform_is_seeded():
    a, b, c = uniform(10, 2, seed=3), uniform(10, 2, seed=3), uniform(10, 2, seed=4)
    assert np.array_equal(a.coords, b.coords) and not np.array_equal(a.coords, c.coords)
    assert np.array_equal(a.coords, np.random.default_rng(3).random((11, 2)))
    with pytest.raises(ValueError, match="n must be >= 1"):
        uniform(0, 2, seed=0)


def test_standard_datasets_sizes_and_prefixes():
    for name, spec in STANDARD_DATASETS.items():
        head = dataset(name, num=2)
        assert len(head) == 2 and head[0].n == spec.n and head[0].n_agents == spec.n_agents
        assert head[0].name == f"{name}#0"
    full = dataset("N50A3")
    assert len(full) == 100
    assert np.array_equal(full[4].coords, np.random.default_rng(2026).random((5, 51, 2))[4])
    with pytest.raises(ValueError, match="unknown dataset 'N20A9'"):
        dataset("N20A9")
    with pytest.raises(ValueError, match="num must be in 1..100"):
        dataset("N20A2", num=0)
    large = dataset("N1000A20")
    assert len(large) == 20 and large[19].coords.shape == (1001, 2)
    assert np.array_equal(large[19].coords, np.random.default_rng(2033).random((20, 1001, 2))[19])
    with pytest.raises(ValueError, match="num must be in 1..20 for N500A10"):
        dataset("N500A10", num=21)


def test_n20a2_is_the_public_reference_set(reference_files):
    ref = next(f for f in reference_files if f.name.startswith("N20A2"))
    stored = load_dataset(ref)
    ours = dataset("N20A2")
    assert all(np.array_equal(a.coords, b.coords) for a, b in zip(stored, ours))


def test_dataset_roundtrip_is_atomic(tmp_path):
    insts = generate_dataset(7, 3, num=4, seed=11)
    path = save_dataset(tmp_path / "sub" / "set.npz", insts, seed=11)
    assert [p.name for p in path.parent.iterdir()] == ["set.npz"]  # no temp file left behind
    back = load_dataset(path)
    assert [i.name for i in back] == [i.name for i in insts]
    assert all(np.array_equal(a.coords, b.coords) and b.n_agents == 3 for a, b in zip(insts, back))
    with pytest.raises(ValueError, match="share n and n_agents"):
        save_dataset(tmp_path / "mixed.npz", [uniform(3, 1, 0), uniform(4, 1, 0)])
    np.savez(tmp_path / "bad.npz", x=np.zeros(3))
    with pytest.raises(ValueError, match="'coords' is missing"):
        load_dataset(tmp_path / "bad.npz")
    with pytest.raises(FileNotFoundError):
        load_dataset(tmp_path / "none.npz")
