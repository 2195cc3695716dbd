from experiments.cli import main
from momtsp_env import dataset, evaluate
from solvers.greedy import greedy_routes


def test_demo_prints_front_and_writes_png(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--preferences", "11"]) == 0
    out = capsys.readouterr().out
    assert "normalized HV (ref (7.0, 6.0))" in out
    png = tmp_path / "demo.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_greedy_follows_the_preference():
    inst = dataset("N20A2", num=1)[0]
    total_first = evaluate(inst, greedy_routes(inst, (1, 0)))
    makespan_first = evaluate(inst, greedy_routes(inst, (0, 1)))
    assert total_first[0] < makespan_first[0] and makespan_first[1] < total_first[1]
    assert greedy_routes(inst, (0.3, 0.7)) == greedy_routes(inst, (0.3, 0.7))
