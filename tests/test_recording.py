"""Rerun recordings (issue 4): written headless, read back with ``rerun.chunk.RrdReader``.

The runs here are built by hand from a small MJCF of the test's own (every geom kind MuJoCo has and
the recording draws), posed by MuJoCo's forward kinematics along a made-up tilt and flywheel
trajectory, so that these tests do not depend on the simulation. ``test_recording_sim.py`` writes
recordings of real (short) simulations.
"""

from __future__ import annotations

import math
import os
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest

from sbtwb_sim import __version__
from sbtwb_sim.errors import InputError
from sbtwb_sim.recording import Entities, RecordingWriter, check_writable, readback, write_recording
from sbtwb_sim.recording.geometry import body_geometry, flywheel_mark
from sbtwb_sim.recording.naming import color_of, make_labels
from sbtwb_sim.sim.config import LoadChange, Push, SensorConfig, SimConfig
from sbtwb_sim.task.result import Event, RunResult

TINY_MJCF = """
<mujoco model="tiny">
  <compiler angle="degree" inertiafromgeom="false"/>
  <asset>
    <mesh name="tetra" vertex="0 0 0  0.05 0 0  0 0.05 0  0 0 0.05"/>
    <material name="red" rgba="0.9 0.1 0.1 1"/>
  </asset>
  <worldbody>
    <geom name="ground" type="plane" size="1 1 0.01" rgba="0.5 0.6 0.5 1"/>
    <body name="frame">
      <joint name="tilt" type="hinge" axis="-1 0 0"/>
      <inertial pos="0 0 0.3" mass="5" diaginertia="0.1 0.1 0.1"/>
      <geom name="beam" type="box" size="0.5 0.02 0.02" pos="0 0 0.3" material="red"/>
      <geom name="rear_wheel" type="cylinder" size="0.15 0.02" pos="-0.45 0 0.15" euler="90 0 0"/>
      <geom name="post" type="capsule" size="0.015 0.1" pos="0.2 0 0.2"/>
      <geom name="lamp" type="sphere" size="0.03" pos="0.5 0 0.35"/>
      <geom name="bag" type="ellipsoid" size="0.06 0.04 0.03" pos="-0.3 0 0.4"/>
      <geom name="gem" type="mesh" mesh="tetra" pos="0 0 0.45"/>
      <geom name="collider" type="box" size="0.1 0.1 0.1" group="3"/>
      <body name="flywheel" pos="0 0 0.4">
        <joint name="flywheel" type="hinge" axis="-1 0 0"/>
        <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.005 0.005"/>
        <geom name="disc" type="cylinder" size="0.13 0.015" euler="0 90 0"/>
      </body>
      <body name="rack" pos="0.3 0 0.25">
        <geom name="rack_box" type="box" size="0.05 0.05 0.01"/>
      </body>
      <body name="payload">
        <geom name="payload_box" type="box" size="0.05 0.05 0.05"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

BODIES = ["frame", "flywheel", "payload"]


# every test of this module runs with Rerun in strict mode (tests/conftest.py)
pytestmark = pytest.mark.usefixtures("rerun_strict")


@pytest.fixture(scope="module")
def tiny_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(TINY_MJCF)


def fake_run(
    model: mujoco.MjModel,
    name: str,
    *,
    duration_s: float = 0.6,
    rate_hz: float = 1000.0,
    tilt0_deg: float = 1.0,
    sensor: bool = False,
    outcome: str = "balanced",
) -> RunResult:
    """A RunResult with MuJoCo body poses along a made-up decaying tilt and a spinning flywheel."""
    n = round(duration_s * rate_hz) + 1
    t = np.arange(n) / rate_hz
    tilt = math.radians(tilt0_deg) * np.exp(-3.0 * t) * np.cos(9.0 * t)
    phi = 40.0 * t**2
    data = mujoco.MjData(model)
    ids = [model.body(b).id for b in BODIES]
    pos = np.zeros((n, len(ids), 3))
    quat = np.zeros((n, len(ids), 4))
    for k in range(n):
        data.qpos[:] = (tilt[k], phi[k])
        mujoco.mj_kinematics(model, data)
        pos[k] = data.xpos[ids]
        quat[k] = data.xquat[ids]
    events = [
        Event(0.2, "push", "push of 15 N for 0.05 s", {"force_n": 15.0, "height_m": 0.4}),
        Event(0.3, "load_on", "2 kg on", {"mass_kg": 2.0, "height_m": 0.3, "offset_m": 0.0}),
        Event(0.5, "load_off", "2 kg off", {"mass_kg": 2.0}),
    ]
    push = (t >= 0.2) & (t < 0.25)
    force = np.where(push, 15.0, 0.0)
    rng = np.random.default_rng(1)
    measured = tilt + (rng.normal(0, 1e-4, n) if sensor else 0.0)
    speed = 80.0 * t
    volts = 12.0 * np.sin(5 * t)
    return RunResult(
        controller=name,
        outcome=outcome,  # type: ignore[arg-type]
        time_s=t,
        tilt_rad=tilt,
        tilt_rate_rad_s=np.gradient(tilt, t),
        tilt_measured_rad=measured,
        wheel_speed_rad_s=speed,
        wheel_speed_measured_rad_s=np.round(speed, 0) if sensor else speed.copy(),
        voltage_cmd_v=volts * 1.5,
        voltage_applied_v=np.clip(volts * 1.5, -15, 15),
        current_a=0.3 * volts,
        disturbance_force_n=force,
        disturbance_torque_nm=force * 0.4,
        body_names=list(BODIES),
        body_pos_m=pos,
        body_quat_wxyz=quat,
        events=[e for e in events if e.time_s <= t[-1]],
        fall_time_s=None,
        settling_time_s=0.4,
        max_abs_tilt_deg=tilt0_deg,
        max_abs_voltage_v=15.0,
        saturated_fraction=0.2,
        final_wheel_speed_rad_s=float(speed[-1]),
        energy_j=1.5,
        physics_steps=2 * (n - 1),
        wall_s=0.01,
        seed=0,
        controller_order=4,
    )


def scenario(text: str = '[scenario]\nname = "tiny"\n', **config) -> SimpleNamespace:
    return SimpleNamespace(
        name="tiny", path=None, text=text, config=SimConfig(duration_s=0.6, **config)
    )


@pytest.fixture(scope="module")
def two_runs(tiny_model, tmp_path_factory):
    runs = [fake_run(tiny_model, "paper_dpp4"), fake_run(tiny_model, "paper_r15", tilt0_deg=2.0)]
    path = tmp_path_factory.mktemp("rrd") / "two.rrd"
    write_recording(path, scenario(), runs, model=tiny_model)
    return path, runs, readback.load(path)


# -- what the file holds -----------------------------------------------------------------------


def test_entity_paths_exist(two_runs):
    _, _, rec = two_runs
    paths = readback.entity_paths(rec)
    for label in ("paper_dpp4", "paper_r15"):
        for root in (
            Entities.TILT,
            Entities.TILT_RATE,
            Entities.WHEEL_SPEED,
            Entities.CURRENT,
            Entities.DISTURBANCE_FORCE,
            Entities.DISTURBANCE_TORQUE,
        ):
            assert f"{root}/{label}" in paths
        assert f"{Entities.VOLTAGE}/{label}/commanded" in paths
        assert f"{Entities.VOLTAGE}/{label}/applied" in paths
        assert f"/events/{label}" in paths
        for body in ("frame", "flywheel"):
            assert f"/world/{label}/{body}" in paths
        assert f"/world/{label}/frame/disturbance" in paths
        assert f"/world/{label}/frame/payload" in paths
        assert f"{Entities.CONTROLLERS}/{label}" in paths
        assert f"{Entities.RESULTS}/{label}" in paths
        # Ideal sensor: no separate measured series.
        assert f"{Entities.TILT_MEASURED}/{label}" not in paths
    for path in (
        Entities.SCENARIO,
        Entities.RUN,
        Entities.VERSION,
        Entities.GROUND + "/geoms/plane",
    ):
        assert path in paths


def test_tilt_series_equals_the_runs(two_runs):
    _, runs, rec = two_runs
    for label, run in zip(("paper_dpp4", "paper_r15"), runs, strict=True):
        t, deg = readback.scalars(rec, f"{Entities.TILT}/{label}")
        assert len(t) == len(run.time_s) == len(deg)
        np.testing.assert_allclose(t, run.time_s, rtol=0, atol=2e-9)  # stored as integer ns
        np.testing.assert_allclose(np.radians(deg), run.tilt_rad, rtol=0, atol=1e-9)
        _, volts = readback.scalars(rec, f"{Entities.VOLTAGE}/{label}/applied")
        np.testing.assert_allclose(volts, run.voltage_applied_v, rtol=0, atol=1e-9)
        _, speed = readback.scalars(rec, f"{Entities.WHEEL_SPEED}/{label}")
        np.testing.assert_allclose(speed, run.wheel_speed_rad_s, rtol=0, atol=1e-9)


def test_series_style_one_colour_per_controller(two_runs):
    _, _, rec = two_runs
    for index, label in enumerate(("paper_dpp4", "paper_r15")):
        expected = color_of(index)
        packed = (expected[0] << 24) | (expected[1] << 16) | (expected[2] << 8) | 0xFF
        for root in (Entities.TILT, Entities.WHEEL_SPEED, Entities.CURRENT):
            _, colors = readback.component(
                rec, f"{root}/{label}", "SeriesLines:colors", timeline=None
            )
            assert colors == [[packed]]
            _, names = readback.component(
                rec, f"{root}/{label}", "SeriesLines:names", timeline=None
            )
            assert names == [[label]]
        _, names = readback.component(
            rec, f"{Entities.VOLTAGE}/{label}/commanded", "SeriesLines:names", timeline=None
        )
        assert names == [[f"{label} commanded"]]
    assert color_of(0) != color_of(1)


def test_transforms_of_frame_and_flywheel_at_every_step(two_runs):
    _, runs, rec = two_runs
    for label, run in zip(("paper_dpp4", "paper_r15"), runs, strict=True):
        for i, body in enumerate(run.body_names[:2]):
            path = f"/world/{label}/{body}"
            t, trans = readback.component(rec, path, "Transform3D:translation")
            t2, quats = readback.component(rec, path, "Transform3D:quaternion")
            assert len(t) == len(t2) == len(run.time_s)
            np.testing.assert_allclose(t, run.time_s, rtol=0, atol=2e-9)
            # Rerun stores poses as float32.
            np.testing.assert_allclose(np.array(trans)[:, 0], run.body_pos_m[:, i], atol=1e-6)
            xyzw = np.array(quats)[:, 0]
            wxyz = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
            np.testing.assert_allclose(wxyz, run.body_quat_wxyz[:, i], atol=1e-6)
    # The flywheel really turns: its orientation differs between the first and the last step.
    _, quats = readback.component(rec, "/world/paper_dpp4/flywheel", "Transform3D:quaternion")
    assert abs(float(np.dot(quats[0][0], quats[-1][0]))) < 0.99


def test_bicycles_stand_side_by_side(two_runs):
    _, _, rec = two_runs
    _, a = readback.component(rec, "/world/paper_dpp4", "Transform3D:translation", timeline=None)
    _, b = readback.component(rec, "/world/paper_r15", "Transform3D:translation", timeline=None)
    gap = np.array(b[0][0]) - np.array(a[0][0])
    # The tiny bicycle is long along x, so they stand apart along y, 2.5 heights (>= 1 m) apart.
    assert abs(gap[0]) < 1e-12 and abs(gap[2]) < 1e-12
    assert abs(gap[1]) >= 1.0


def test_blueprint_is_in_the_file(two_runs):
    _, _, rec = two_runs
    assert rec.blueprint_chunks, "no blueprint store"
    views = []
    for path, chunks in rec.blueprint_chunks.items():
        if not path.startswith("/view/") or path.count("/") != 2:
            continue
        for chunk in chunks:
            batch = chunk.to_record_batch()

            def first(column: str, batch=batch):
                if column not in batch.schema.names:
                    return None
                value = batch.column(column).to_pylist()[0]
                return value[0] if isinstance(value, list) else value

            views.append(
                (
                    first("ViewBlueprint:class_identifier"),
                    first("ViewBlueprint:space_origin"),
                    first("ViewBlueprint:display_name"),
                )
            )
    kinds = [v[0] for v in views]
    assert "3D" in kinds
    names = " | ".join(str(v[2]) for v in views if v[0] == "TimeSeries")
    for word in ("Tilt", "voltage", "Flywheel speed"):
        assert word in names
    assert ("3D", Entities.WORLD) in [(v[0], v[1]) for v in views]


def test_static_properties(two_runs):
    _, runs, rec = two_runs
    _, text = readback.component(rec, Entities.SCENARIO, "TextDocument:text", timeline=None)
    assert 'name = "tiny"' in text[0][0]
    _, version = readback.component(rec, Entities.VERSION, "sbtwb_sim", timeline=None)
    assert version == [[__version__]]
    _, rate = readback.component(rec, Entities.RUN, "loop_rate_hz", timeline=None)
    assert rate == [[1000.0]]
    # paper_dpp4 is a controller file: its printed coefficients and realisation are stored.
    path = f"{Entities.CONTROLLERS}/paper_dpp4"
    _, order = readback.component(rec, path, "order", timeline=None)
    assert order == [[4]]
    _, num = readback.component(rec, path, "transfer_function.num", timeline=None)
    assert num[0][0] == pytest.approx(-1.063e4)
    _, doc = readback.component(rec, path, "TextDocument:text", timeline=None)
    assert "State-space realisation" in doc[0][0] and "A (4x4)" in doc[0][0]
    _, outcome = readback.component(rec, f"{Entities.RESULTS}/paper_r15", "outcome", timeline=None)
    assert outcome == [[runs[1].outcome]]


def test_events_on_the_timeline(two_runs):
    _, runs, rec = two_runs
    t, texts = readback.component(rec, "/events/paper_dpp4", "TextLog:text")
    kinds = [row[0].split("]")[0].strip("[") for row in texts]
    assert kinds == ["push", "load_on", "load_off", "outcome"]
    np.testing.assert_allclose(t, [0.2, 0.3, 0.5, runs[0].time_s[-1]], atol=2e-9)
    # The arrow appears when the push starts and is cleared when it ends.
    t, vectors = readback.component(rec, "/world/paper_dpp4/frame/disturbance", "Arrows3D:vectors")
    np.testing.assert_allclose(t, [0.2, 0.25], atol=2e-9)
    assert len(vectors[0]) == 1 and vectors[1] == []
    assert vectors[0][0][1] > 0  # +15 N pushes towards +theta, which is +y for axis -x
    t, centers = readback.component(rec, "/world/paper_dpp4/frame/payload", "Ellipsoids3D:centers")
    np.testing.assert_allclose(t, [0.3, 0.5], atol=2e-9)
    assert len(centers[0]) == 1 and centers[1] == []


# -- variants ------------------------------------------------------------------------------------


def test_sensor_model_adds_measured_series(tiny_model, tmp_path):
    run = fake_run(tiny_model, "paper_dpp4", sensor=True)
    path = write_recording(
        tmp_path / "imu.rrd", scenario(sensor=SensorConfig(model="imu")), [run], model=tiny_model
    )
    rec = readback.load(path)
    _, deg = readback.scalars(rec, f"{Entities.TILT_MEASURED}/paper_dpp4")
    np.testing.assert_allclose(np.radians(deg), run.tilt_measured_rad, rtol=0, atol=1e-9)
    assert f"{Entities.WHEEL_SPEED_MEASURED}/paper_dpp4" in readback.entity_paths(rec)
    _, sensor = readback.component(rec, Entities.RUN, "sensor.model", timeline=None)
    assert sensor == [["imu"]]


def test_repeated_controller_names_get_distinct_labels(tiny_model, tmp_path):
    runs = [fake_run(tiny_model, "paper_dpp4"), fake_run(tiny_model, "paper_dpp4", tilt0_deg=2)]
    path = write_recording(
        tmp_path / "sweep.rrd",
        scenario(),
        runs,
        model=tiny_model,
        names=["paper_dpp4 theta0_deg=1", "paper_dpp4 theta0_deg=2"],
    )
    rec = readback.load(path)
    paths = readback.entity_paths(rec)
    assert f"{Entities.TILT}/paper_dpp4_theta0_deg_1" in paths
    assert f"{Entities.TILT}/paper_dpp4_theta0_deg_2" in paths
    assert make_labels(["a b", "a_b", "a/b"]) == ["a_b", "a_b_2", "a_b_3"]


def test_payload_and_push_from_config_when_events_lack_data(tiny_model, tmp_path):
    run = fake_run(tiny_model, "paper_dpp4")
    run.events = []
    config = {
        "pushes": (Push(time_s=0.2, force_n=15.0, duration_s=0.05, height_m=0.25),),
        "loads": (LoadChange(mass_kg=1.0, height_m=0.2, add_s=0.1, remove_s=None),),
    }
    path = write_recording(tmp_path / "cfg.rrd", scenario(**config), [run], model=tiny_model)
    rec = readback.load(path)
    _, origins = readback.component(rec, "/world/paper_dpp4/frame/disturbance", "Arrows3D:origins")
    _, vectors = readback.component(rec, "/world/paper_dpp4/frame/disturbance", "Arrows3D:vectors")
    tip = np.array(origins[0][0]) + np.array(vectors[0][0])
    np.testing.assert_allclose(tip, [0.0, 0.0, 0.25], atol=1e-6)  # where the push acts
    t, centers = readback.component(rec, "/world/paper_dpp4/frame/payload", "Ellipsoids3D:centers")
    np.testing.assert_allclose(t, [0.1], atol=2e-9)
    np.testing.assert_allclose(centers[0][0], [0.0, 0.0, 0.2], atol=1e-6)


# -- geometry ----------------------------------------------------------------------------------


def test_geometry_from_the_mjcf(tiny_model):
    shapes = body_geometry(tiny_model, BODIES)
    frame = {s.name: s for s in shapes["frame"]}
    # The rack has no stored pose: its geom rides on the frame at its reference pose.
    assert set(frame) == {"beam", "rear_wheel", "post", "lamp", "bag", "gem", "rack_box"}
    assert frame["rack_box"].pos_m == pytest.approx([0.3, 0.0, 0.25])
    assert frame["beam"].rgba == pytest.approx([0.9, 0.1, 0.1, 1.0])  # from its material
    assert frame["gem"].kind == "mesh" and frame["gem"].faces.shape[1] == 3
    # Collision-only geoms (group 3) and the payload (drawn from the load events) are left out.
    assert "payload" not in shapes
    assert [s.name for s in shapes[""]] == ["ground"]
    disc = shapes["flywheel"][0]
    assert disc.kind == "cylinder" and disc.size_m[:2] == pytest.approx([0.13, 0.015])
    mark = flywheel_mark(shapes["flywheel"])
    assert mark is not None and mark.kind == "box"
    # The mark is off the axis (so it shows the rotation), inside the disc's radius.
    assert 0.0 < np.linalg.norm(mark.pos_m) < 0.13


def test_capsule_translation_is_its_end(two_runs):
    _, _, rec = two_runs
    _, starts = readback.component(
        rec, "/world/paper_dpp4/frame/geoms/capsule", "Capsules3D:translations", timeline=None
    )
    _, lengths = readback.component(
        rec, "/world/paper_dpp4/frame/geoms/capsule", "Capsules3D:lengths", timeline=None
    )
    # MuJoCo's capsule "post" is centred at z = 0.2 with half length 0.1; Rerun's starts at its end.
    np.testing.assert_allclose(starts[0][0], [0.2, 0.0, 0.1], atol=1e-6)
    assert lengths[0][0] == pytest.approx(0.2)


# -- paths, interruption -------------------------------------------------------------------------


def test_check_writable_rejects_bad_paths(tmp_path):
    check_writable(tmp_path / "ok.rrd")
    (tmp_path / "ok.rrd").write_text("")  # an existing file as the parent of the next path
    for bad, words in (
        (tmp_path / "x.txt", "must end in .rrd"),
        (tmp_path / "missing" / "x.rrd", "does not exist"),
        (tmp_path / "ok.rrd" / "x.rrd", "is a file, not a folder"),
    ):
        with pytest.raises(InputError, match=words) as info:
            check_writable(bad)
        assert info.value.key == "path" and "\n" not in info.value.one_line()
    folder = tmp_path / "dir.rrd"
    folder.mkdir()
    with pytest.raises(InputError, match="is a folder"):
        check_writable(folder)


@pytest.mark.skipif(os.geteuid() == 0 if hasattr(os, "geteuid") else True, reason="root writes")
def test_check_writable_rejects_read_only_folder(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        with pytest.raises(InputError, match="cannot write"):
            check_writable(folder / "x.rrd")
    finally:
        folder.chmod(0o700)


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux procfs")
def test_check_writable_rejects_folder_even_root_cannot_write():
    # procfs refuses new files for every user, root included, so this runs in CI (as root) too
    with pytest.raises(InputError, match="cannot write") as info:
        check_writable("/proc/sbtwb-test.rrd")
    assert info.value.key == "path" and "\n" not in info.value.one_line()


def test_interrupt_keeps_everything_so_far(tiny_model, tmp_path):
    full = fake_run(tiny_model, "paper_dpp4")
    partial = fake_run(tiny_model, "paper_r15", duration_s=0.25)
    path = tmp_path / "stopped.rrd"
    with pytest.raises(KeyboardInterrupt):
        with RecordingWriter(path, scenario(), model=tiny_model, expected_runs=3) as writer:
            writer.add(full)
            writer.add(partial, interrupted=True)
            raise KeyboardInterrupt
    assert path.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["stopped.rrd"]  # no temporary left
    rec = readback.load(path)
    t, _ = readback.scalars(rec, f"{Entities.TILT}/paper_r15")
    assert len(t) == len(partial.time_s)
    _, texts = readback.component(rec, "/events/paper_r15", "TextLog:text")
    assert texts[-1][0].startswith("[interrupted]")
    assert rec.blueprint_chunks
    # The file is complete (footer and manifest): the lazy, indexed store opens it too.
    from rerun.chunk import RrdReader

    assert len(RrdReader(path).store()) > 0


def test_error_leaves_no_file(tiny_model, tmp_path):
    path = tmp_path / "failed.rrd"
    with pytest.raises(RuntimeError):
        with RecordingWriter(path, scenario(), model=tiny_model) as writer:
            writer.add(fake_run(tiny_model, "paper_dpp4"))
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_existing_file_replaced_only_at_the_end(tiny_model, tmp_path):
    path = tmp_path / "old.rrd"
    path.write_bytes(b"previous")
    writer = RecordingWriter(path, scenario(), model=tiny_model)
    writer.add(fake_run(tiny_model, "paper_dpp4"))
    assert path.read_bytes() == b"previous"
    writer.close()
    assert readback.entity_paths(readback.load(path))


def test_spawn_tees_to_the_viewer_and_still_writes_the_file(tiny_model, tmp_path, monkeypatch):
    import rerun as rr

    from sbtwb_sim.recording import writer

    calls = []
    monkeypatch.setattr(writer, "check_viewer", lambda *a, **k: None)  # no display needed here
    monkeypatch.setattr(rr, "spawn", lambda **kwargs: calls.append(kwargs))
    # The viewer's gRPC sink, replaced by a second file that receives the same stream.
    monkeypatch.setattr(rr, "GrpcSink", lambda *a, **k: rr.FileSink(str(tmp_path / "viewer.rrd")))
    path = write_recording(
        tmp_path / "spawned.rrd",
        scenario(),
        [fake_run(tiny_model, "paper_dpp4")],
        model=tiny_model,
        spawn=True,
    )
    assert len(calls) == 1 and calls[0]["connect"] is False
    assert calls[0]["recording"] is not None  # the recording's own stream, not the global one
    for file in (path, tmp_path / "viewer.rrd"):
        rec = readback.load(file)
        _, deg = readback.scalars(rec, f"{Entities.TILT}/paper_dpp4")
        assert len(deg) == 601 and rec.blueprint_chunks


def test_diverged_run_keeps_its_finite_poses(tiny_model, tmp_path):
    run = fake_run(tiny_model, "paper_dpp3", outcome="diverged")
    run.tilt_rad[-3:] = np.nan
    run.body_pos_m[-3:] = np.nan
    run.body_quat_wxyz[-3:] = np.nan
    path = write_recording(tmp_path / "nan.rrd", scenario(), [run], model=tiny_model)
    rec = readback.load(path)
    t, deg = readback.scalars(rec, f"{Entities.TILT}/paper_dpp3")
    assert len(t) == len(run.time_s) and np.isnan(deg[-3:]).all()
    t, trans = readback.component(rec, "/world/paper_dpp3/frame", "Transform3D:translation")
    np.testing.assert_allclose(t, run.time_s[:-3], atol=2e-9)
    assert np.isfinite(np.array(trans)).all()
    _, texts = readback.component(rec, "/events/paper_dpp3", "TextLog:text")
    _, levels = readback.component(rec, "/events/paper_dpp3", "TextLog:level")
    assert texts[-1][0].startswith("[outcome] paper_dpp3: diverged") and levels[-1] == ["ERROR"]
