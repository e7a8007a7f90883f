"""Running campaigns: identical results whatever the executor, nothing lost when interrupted."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from sbtwb_sim import controllers
from sbtwb_sim.campaign.runner import run_campaign
from sbtwb_sim.campaign.spec import load_campaign
from sbtwb_sim.cli import main
from sbtwb_sim.errors import InputError
from sbtwb_sim.loop import simulate

BASE = """\
[scenario]
controllers = ["paper_dpp4"]
[simulation]
duration_s = {duration}
supply_v = 15.0
settle_hold_s = 0.1
[sensor]
model = "imu"
[[push]]
time_s = 0.1
force_n = 1.0
duration_s = 0.1
height_m = 0.4
"""
CAMPAIGN = """\
[campaign]
scenario = "base.toml"
controllers = {controllers}
samples = {samples}
seed = 5
batch_size = {batch}
worst = 1
[distributions]
"bike.m1" = {{ dist = "normal", mean = 10.0, std = 0.5, low = 9.0, high = 11.0 }}
"push.0.force_n" = {{ dist = "uniform", low = -12.0, high = 12.0 }}
"simulation.seed" = {{ dist = "seed" }}
"""
PAIR = '["paper_dpp4", "paper_r15"]'


def _campaign(
    tmp_path: Path,
    *,
    duration: float = 0.3,
    samples: int = 10,
    batch: int = 4,
    controllers: str = PAIR,
) -> Path:
    tmp_path.mkdir(parents=True, exist_ok=True)
    (tmp_path / "base.toml").write_text(BASE.format(duration=duration))
    path = tmp_path / "c.toml"
    path.write_text(CAMPAIGN.format(samples=samples, batch=batch, controllers=controllers))
    return path


def _rows(table_or_path) -> list[dict]:
    table = pq.read_table(table_or_path) if isinstance(table_or_path, Path) else table_or_path
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in table.to_pylist()]


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> tuple[Path, list[dict]]:
    """The campaign run serially in this process, in batches of 4."""
    folder = tmp_path_factory.mktemp("reference")
    path = _campaign(folder)
    run = run_campaign(load_campaign(path), folder / "out", workers=1)
    assert run.executor == "serial"
    return path, _rows(run.table)


def test_rows_are_the_runs_of_sbtwb_run(reference) -> None:
    path, rows = reference
    campaign = load_campaign(path)
    assert len(rows) == 20
    assert [(r["controller"], r["sample"]) for r in rows] == [
        (c, i) for c in ("paper_dpp4", "paper_r15") for i in range(10)
    ]
    from sbtwb_sim.campaign.sampling import draw

    samples = draw(campaign)
    for row in (rows[3], rows[17]):
        i = row["sample"]
        assert row["bike.m1"] == samples.values["bike.m1"][i]
        assert row["simulation.seed"] == samples.configs[i].seed
        result = simulate(
            samples.configs[i],
            controllers.load(row["controller"]),
            name=row["controller"],
            params=samples.params[i],
        )
        expected = result.summary()
        expected.pop("wall_s")
        # Bit for bit: a bicycle's arithmetic in the kernel does not depend on its neighbours.
        assert _same([row], [{**row, **expected}], rel=0.0)


def _same(a: list[dict], b: list[dict], rel: float) -> bool:
    """Row by row: equal text and integers, floats within ``rel`` (relative)."""
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.keys() == y.keys()
        for key in x:
            u, v = x[key], y[key]
            if isinstance(u, float) and isinstance(v, float):
                assert abs(u - v) <= rel * max(abs(u), abs(v), 1e-300), (key, u, v)
            else:
                assert u == v, (key, u, v)
    return True


def test_process_pool_gives_identical_rows(reference, tmp_path) -> None:
    path, rows = reference
    run = run_campaign(load_campaign(path), tmp_path / "out", workers=2)
    assert run.executor == "pool"
    assert _rows(run.table) == rows
    assert _rows(tmp_path / "out" / "runs.parquet") == rows


def test_other_batch_sizes_give_identical_rows(reference, tmp_path) -> None:
    """Other neighbours in the kernel change nothing: the bicycles are independent (theory),
    and the kernel's arithmetic per bicycle is the same for any batch size."""
    path, rows = reference
    for size in (1, 3, 10):
        run = run_campaign(load_campaign(path), tmp_path / f"out{size}", batch_size=size)
        assert _rows(run.table) == rows


def test_dask_cluster_of_two_workers_gives_identical_rows(reference, tmp_path) -> None:
    """A 2-worker LocalCluster on the loopback, reached as ``--scheduler tcp://127.0.0.1:PORT``."""
    distributed = pytest.importorskip("distributed")
    path, rows = reference
    t0 = time.perf_counter()
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        run = run_campaign(load_campaign(path), tmp_path / "out", scheduler=address)
        assert len(cluster.workers) == 2
    assert run.executor == "dask"
    assert _rows(run.table) == rows
    assert time.perf_counter() - t0 < 120  # start-up of two worker processes included


@pytest.mark.slow
def test_dask_local_option_gives_identical_rows(reference, tmp_path, capsys) -> None:
    pytest.importorskip("distributed")
    path, rows = reference
    out = tmp_path / "out"
    code = main(["campaign", str(path), "--out", str(out), "--dask-local", "2", "--json"])
    assert code == 0 and json.loads(capsys.readouterr().out)["executor"] == "dask"
    assert _rows(out / "runs.parquet") == rows


def test_unreachable_scheduler_is_one_line(reference, tmp_path, capsys) -> None:
    pytest.importorskip("distributed")
    path, _ = reference
    import socket

    with socket.socket() as s:  # a loopback port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    code = main(
        [
            "campaign",
            str(path),
            "--out",
            str(tmp_path / "o"),
            "--scheduler",
            f"tcp://127.0.0.1:{port}",
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--scheduler" in err[0]
    assert not (tmp_path / "o").exists()


def test_batches_run_largest_first(tmp_path) -> None:
    """Each controller's short last batch is handed out at the end (it fills the tail)."""
    sizes: list[int] = []
    path = _campaign(tmp_path)  # 10 samples in batches of 4, two controllers: 4, 4, 2 each
    run_campaign(load_campaign(path), tmp_path / "out", workers=1, on_batch=sizes.append)
    assert sizes == [4, 4, 4, 4, 2, 2]


def test_resume_after_an_interruption_computes_only_what_is_missing(
    reference, tmp_path, capsys
) -> None:
    path, rows = reference
    campaign = load_campaign(path)
    seen = []

    def stop_after_two(runs: int) -> None:
        seen.append(runs)
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(campaign, tmp_path / "out", workers=1, on_batch=stop_after_two)
    assert len(list((tmp_path / "out" / "batches").glob("*.parquet"))) == 2
    assert not (tmp_path / "out" / "runs.parquet").exists()
    with pytest.raises(InputError, match="pass `resume` to continue it") as info:
        run_campaign(campaign, tmp_path / "out", workers=1)
    assert "--" not in info.value.one_line().replace(str(tmp_path), "")  # no option names
    # the command names its options instead
    assert main(["campaign", str(path), "--out", str(tmp_path / "out"), "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out = " in err[0]
    assert "pass --resume to continue it, or choose another --out" in err[0]
    with pytest.raises(InputError, match="different campaign"):
        run_campaign(campaign, tmp_path / "out", workers=1, resume=True, samples=11)
    stale = tmp_path / "out" / "batches" / ".00-0000008.parquet.x1.tmp"  # a killed write
    stale.write_bytes(b"PAR1 half a file")
    with pytest.raises(InputError, match="batch_size = 5: differs from the batch size 4"):
        run_campaign(campaign, tmp_path / "out", workers=1, resume=True, batch_size=5)
    argv = ["campaign", str(path), "--out", str(tmp_path / "out"), "--resume"]
    assert main([*argv, "--batch-size", "5", "--workers", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--batch-size = 5: differs from the batch size 4" in err[0]
    run = run_campaign(campaign, tmp_path / "out", workers=2, resume=True)
    assert not stale.exists()
    assert run.reused == 8 and run.computed == 12
    assert _rows(run.table) == rows
    again = run_campaign(campaign, tmp_path / "out", resume=True)
    assert again.computed == 0 and _rows(again.table) == rows
    assert [i["computed_runs"] for i in again.invocations] == [8, 12]
    assert again.invocations[0]["stopped"] and "stopped" not in again.invocations[1]


def test_command_writes_table_summary_report_figures_and_recording(tmp_path, capsys) -> None:
    path = _campaign(tmp_path, samples=6, controllers='["paper_dpp4"]')
    out = tmp_path / "out"
    code = main(["campaign", str(path), "--out", str(out), "--workers", "1", "--json"])
    captured = capsys.readouterr()
    assert code == 0
    assert captured.err == ""  # no progress bar under --json
    doc = json.loads(captured.out)
    assert doc == json.loads((out / "summary.json").read_text())
    entry = doc["per_controller"]["paper_dpp4"]
    assert entry["runs"] == 6
    assert sum(e["count"] for e in entry["outcomes"].values()) == 6
    for e in entry["outcomes"].values():
        assert e["wilson95"][0] <= e["probability"] <= e["wilson95"][1]
    assert [r["key"] for r in entry["importance"]["ranking"]] != []
    assert "simulation.seed" not in [r["key"] for r in entry["importance"]["ranking"]]
    assert doc["worst"] and all(w["reproduced"] for w in doc["worst"])
    report = (out / "report.md").read_text()
    for name in doc["files"]["figures"]:
        png = (out / name).read_bytes()
        assert png.startswith(b"\x89PNG") and f"({name})" in report
    assert (out / "worst.rrd").stat().st_size > 0
    assert oct((out / "runs.parquet").stat().st_mode & 0o777) == oct(0o666 & ~_umask())
    assert len(pq.read_table(out / "runs.parquet")) == 6

    code = main(["campaign", str(path), "--out", str(tmp_path / "o2"), "--workers", "1"])
    err = capsys.readouterr().err
    assert code == 0 and "run/s" in err and "6/6" in err  # tqdm: rate and count


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_worst_runs_are_drawn_with_their_own_bicycle(tmp_path) -> None:
    """The recording of the worst runs draws each bicycle from its sample's parameters (here the
    flywheel height h2, which places the motor and the flywheel mount on the frame)."""
    from sbtwb_sim.campaign import report
    from sbtwb_sim.physics.parts import GEOMETRY
    from sbtwb_sim.recording import readback

    path = _campaign(tmp_path, samples=2, controllers='["paper_dpp4"]')
    text = path.read_text().replace(
        '"simulation.seed"',
        '"bike.h2" = { dist = "uniform", low = 0.25, high = 0.3 }\n"simulation.seed"',
    )
    path.write_text(text)
    run = run_campaign(load_campaign(path), tmp_path / "out", workers=1)
    worst = report.worst_runs(run, 2)
    rrd = tmp_path / "worst.rrd"
    assert all(report.write_recording(run, worst, rrd))
    rec = readback.load(rrd)
    rf = GEOMETRY["flywheel_diameter_m"] / 2
    for w in worst:
        h2 = run.samples.params[w["sample"]].h2
        assert 0.25 <= h2 <= 0.3  # not the base scenario's 0.205
        frame = next(
            e
            for e in readback.entity_paths(rec)
            if e.endswith("/frame/geoms/box") and f"sample_{w['sample']}" in e
        )
        _, rows = readback.component(rec, frame, "Boxes3D:centers", timeline=None)
        _, labels = readback.component(rec, frame, "Boxes3D:labels", timeline=None)
        mount = rows[0][labels[0].index("flywheel_mount")]
        assert mount[2] == pytest.approx(h2 - rf / 2 - 0.02, abs=1e-6)


def test_missing_extra_is_one_line_naming_it(tmp_path, monkeypatch, capsys) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "pyarrow" else real(name)
    )
    code = main(["campaign", "paper_uncertainty", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "'campaign' extra" in err[0] and "pyarrow" in err[0]
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("args", "key"),
    [
        (["--samples", "0"], "--samples"),
        (["--workers", "0"], "--workers"),
        (["--scheduler", "http://x"], "--scheduler"),
        (["--controller", "paper_nope"], "--controller"),
    ],
)
def test_bad_options_exit_2(tmp_path, capsys, args, key) -> None:
    code = main(["campaign", "paper_uncertainty", "--out", str(tmp_path / "o"), *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and key in err[0]


# -- interruptions of a real process ----------------------------------------------------------


def _start(path: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "sbtwb_sim.cli", "campaign", str(path), "--out", str(out), *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own process group, so the test can clean it up
    )


def _wait_for_batches(out: Path, proc: subprocess.Popen, count: int = 1) -> None:
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if len(list((out / "batches").glob("*.parquet"))) >= count:
            return
        if proc.poll() is not None:
            pytest.fail(f"the campaign ended early: {proc.stderr.read().decode()}")
        time.sleep(0.01)
    pytest.fail("no batch finished in time")


def _cleanup(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=30)


@pytest.fixture(scope="module")
def longer(tmp_path_factory) -> tuple[Path, list[dict]]:
    """A campaign long enough to be interrupted (1 controller, 96 samples, batches of 2: the
    batched kernel runs a batch in about 0.1 s, so a shorter one may end before the signal)."""
    folder = tmp_path_factory.mktemp("longer")
    path = _campaign(folder, duration=2.0, samples=96, batch=2, controllers='["paper_dpp4"]')
    run = run_campaign(load_campaign(path), folder / "out", workers=1)
    return path, _rows(run.table)


@pytest.mark.parametrize("workers", ["1", pytest.param("2", marks=pytest.mark.slow)])
def test_killed_main_process_resumes_to_the_same_table(longer, tmp_path, workers) -> None:
    path, rows = longer
    out = tmp_path / "out"
    psutil = pytest.importorskip("psutil")
    proc = _start(path, out, "--workers", workers, "--json")
    try:
        _wait_for_batches(out, proc)
        main_process = psutil.Process(proc.pid)
        direct = set(main_process.children())  # the fork server, the resource tracker
        workers_ = [p for p in main_process.children(recursive=True) if p not in direct]
        assert len(workers_) == (0 if workers == "1" else 2)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        # The pool's workers notice within about a second and stop (no orphan simulating).
        _, alive = psutil.wait_procs(workers_, timeout=20)
        assert not alive
    finally:
        _cleanup(proc)
    done = len(list((out / "batches").glob("*.parquet")))
    assert 1 <= done < 48 and not (out / "runs.parquet").exists()
    assert main(["campaign", str(path), "--out", str(out), "--resume", "--json"]) == 0
    assert _rows(out / "runs.parquet") == rows


@pytest.mark.slow
def test_ctrl_c_stops_with_130_and_resumes_to_the_same_table(longer, tmp_path) -> None:
    path, rows = longer
    out = tmp_path / "out"
    proc = _start(path, out, "--workers", "2", "--json")
    try:
        _wait_for_batches(out, proc)
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=60)
        err = proc.stderr.read().decode()
    finally:
        _cleanup(proc)
    assert code == 130 and "--resume" in err
    assert not (out / "runs.parquet").exists()
    assert main(["campaign", str(path), "--out", str(out), "--resume", "--json"]) == 0
    assert _rows(out / "runs.parquet") == rows


@pytest.mark.slow
def test_killed_worker_stops_with_1_and_resumes_to_the_same_table(longer, tmp_path) -> None:
    psutil = pytest.importorskip("psutil")
    path, rows = longer
    out = tmp_path / "out"
    proc = _start(path, out, "--workers", "2", "--json")
    try:
        _wait_for_batches(out, proc)
        # The pool's workers are forks of the fork server, a child of the main process.
        servers = [
            p for p in psutil.Process(proc.pid).children() if "forkserver" in " ".join(p.cmdline())
        ]
        workers = [w for server in servers for w in server.children()]
        assert workers, "no pool worker found"
        workers[0].kill()
        code = proc.wait(timeout=60)
        err = proc.stderr.read().decode()
    finally:
        _cleanup(proc)
    assert code == 1 and "worker" in err and "--resume" in err
    assert not (out / "runs.parquet").exists()
    assert main(["campaign", str(path), "--out", str(out), "--resume", "--json"]) == 0
    assert _rows(out / "runs.parquet") == rows


def test_text_and_mixed_choices_and_no_distribution_assemble(tmp_path) -> None:
    path = _campaign(tmp_path / "a", samples=4, controllers='["paper_dpp4"]')
    text = path.read_text().split("[distributions]")[0]
    path.write_text(
        text
        + "[distributions]\n"
        + '"simulation.supply_v" = { dist = "choice", values = ["unlimited", 15.0] }\n'
        + '"sensor.model" = { dist = "choice", values = ["ideal", "imu"] }\n'
    )
    run = run_campaign(load_campaign(path), tmp_path / "a" / "out", workers=1)
    supply = run.table["simulation.supply_v"].to_pylist()
    assert set(supply) <= {"unlimited", "15.0"} and len(run.table) == 4
    assert set(run.table["sensor.model"].to_pylist()) <= {"ideal", "imu"}

    bare = _campaign(tmp_path / "b", samples=3, controllers='["paper_dpp4"]')
    bare.write_text(bare.read_text().split("[distributions]")[0])
    run = run_campaign(load_campaign(bare), tmp_path / "b" / "out", workers=1)
    rows = _rows(run.table)
    assert [r["sample"] for r in rows] == [0, 1, 2]
    assert rows[0] == {**rows[1], "sample": 0} == {**rows[2], "sample": 0}  # the same bicycle
