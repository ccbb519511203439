"""Post-evaluation dataset, snapshots, and the figures drawn from them."""
from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from PIL import Image

from conftest import assert_figure
from sbotlab.analysis import behaviour, records, roles
from sbotlab.cli import main
from sbotlab.data import contracts, io
from sbotlab.engine import ctrnn, orientations
from sbotlab.plots import figures
from sbotlab.stages import posteval


def random_genotype(seed=3):
    return np.random.default_rng(seed).uniform(-10, 10, ctrnn.GENOTYPE_LENGTH)


def write_selection(path, genotype):
    """A selection.nc built from its contract, holding ``genotype`` as the chosen controller."""
    ds = contracts.SELECTION.build(sizes={"member": 1, "duplet": 1, "evolution_run": 1}, chosen_genotype=genotype,
                                   chosen_run=4, chosen_generation=17, chosen_member=0, fallback_used=True)
    io.write_dataset(ds, path, contract=contracts.SELECTION)
    return path


def synthetic_posteval(n=20, seed=0, no_success=(2,)):
    """A posteval-like dataset from hand-made records: L always grips in asymmetric duplets, 50/50 in symmetric."""
    rng = np.random.default_rng(seed)
    d = orientations.duplets(8)
    sym = orientations.is_symmetric(d)
    success = rng.random((len(d), n)) < 0.9
    success[list(no_success)] = False
    grip_l = np.where(sym[:, None], rng.random((len(d), n)) < 0.5, True)
    gripper = np.where(success, np.where(grip_l, 0, 1), -1).astype(np.int8)
    ds = contracts.POSTEVAL.build(
        success=success, gripper=gripper, fitness=np.where(success, 100.0, 1.0),
        end_step=np.full(success.shape, 120), alpha=np.degrees(d[:, 0]), beta=np.degrees(d[:, 1]), symmetric=sym,
        attrs={"theta_n": 8, "chosen_run": 4, "chosen_generation": 17, "fallback_used": 1},
    )
    return contracts.POSTEVAL.validate(roles.summarise(ds))


# ------------------------------------------------------------ pure helpers


def test_snapshot_steps_rule():
    assert posteval.snapshot_steps(30).tolist() == [0, 10, 15, 20, 30]
    assert posteval.snapshot_steps(250).tolist() == [0, 83, 125, 240, 250]
    assert posteval.snapshot_steps(4).tolist() == [0, 1, 2, 3, 4]
    assert posteval.snapshot_steps(0).tolist() == [0, 0, 0, 0, 0]
    for T in range(0, 60):
        s = posteval.snapshot_steps(T)
        assert np.all(np.diff(s) >= 0) and s[0] == 0 and s[-1] == T


def test_typical_trial():
    end = np.array([10, 50, 30, 200, 40])
    assert posteval.typical_trial(end, [True] * 5) == 4  # median 40
    assert posteval.typical_trial(end, [True, True, False, False, False]) == 0  # median 30: tie, lowest index
    assert posteval.typical_trial(end, [False] * 5) is None
    assert posteval.typical_trial(end, [True] * 5, prefer=[False, False, False, True, False]) == 3


def test_to_duplet_trial_places_shuffled_records():
    d = orientations.duplets(2)
    n = 3
    duplet = np.repeat(np.arange(3), n)
    repeat = np.tile(np.arange(n), 3)
    order = np.random.default_rng(0).permutation(9)
    gripper = np.where(repeat == 1, -1, duplet % 2).astype(np.int8)
    res = xr.Dataset(
        {
            "gripped": ("trial", gripper[order] >= 0),
            "gripper": ("trial", gripper[order]),
            "F": ("trial", (10.0 * duplet + repeat)[order]),
            "end_step": ("trial", np.full(9, 7)),
            "n_collisions": ("trial", np.zeros(9, int)),
            "d_rr": ("trial", np.ones(9)),
        },
        coords={"duplet": ("trial", duplet[order]), "repeat": ("trial", repeat[order]),
                "distance": ("trial", np.full(9, 26.0))},
    )
    ds = records.to_duplet_trial(res, d, n)
    np.testing.assert_array_equal(ds["fitness"].values, [[0, 1, 2], [10, 11, 12], [20, 21, 22]])
    np.testing.assert_allclose(ds["success_rate"].values, [2 / 3] * 3)
    np.testing.assert_array_equal(ds["role_ratio"].values, [1.0, 1.0, 1.0])
    np.testing.assert_array_equal(ds["l_gripper_fraction"].values, [1.0, 0.0, 1.0])
    assert ds["symmetric"].values.tolist() == [True, False, True]
    assert ds["alpha"].values.tolist() == [0.0, 0.0, 180.0] and ds["beta"].values.tolist() == [0.0, 180.0, 180.0]


# ---------------------------------------------------------- engine-backed


@pytest.fixture(scope="module")
def selection_path(tmp_path_factory):
    return write_selection(tmp_path_factory.mktemp("pe") / "selection.nc", random_genotype())


def test_posteval_schema_and_end_criterion(selection_path, tmp_path):
    out = tmp_path / "posteval.nc"
    assert main(["posteval", "--selection", str(selection_path), "--out", str(out), "--theta-n", "2",
                 "--trials-per-duplet", "4", "--seed", "5"]) == 0
    ds = contracts.load_posteval(out)
    assert ds["success"].dims == ("duplet", "trial") and ds.sizes == {"duplet": 3, "trial": 4}
    for name in ("alpha", "beta", "symmetric"):
        assert ds[name].dims == ("duplet",)
    assert ds["alpha"].attrs["units"] == "degree"
    assert ds["success"].dtype == bool and ds["symmetric"].dtype == bool and ds["gripper"].dtype == np.int8
    assert ds["success_rate"].dims == ("duplet",) and ds["role_ratio"].dims == ("duplet",)
    np.testing.assert_array_equal(ds["success"].values, ds["gripper"].values >= 0)
    np.testing.assert_allclose(ds["success_rate"].values, roles.success_rate(ds["success"]).values)
    np.testing.assert_array_equal(np.isnan(ds["role_ratio"].values), ds["n_success"].values == 0)
    # the trial ends at a grip, at the first penalised collision, or after 250 steps
    assert ds["n_collisions"].max() <= 1
    assert np.all(ds["success"] | (ds["n_collisions"] == 1) | (ds["end_step"] == 250))
    assert ds.attrs["max_collisions"] == 1 and "first penalised collision" in ds.attrs["end_criterion"]
    assert ds.attrs["chosen_run"] == 4 and ds.attrs["chosen_generation"] == 17 and ds.attrs["fallback_used"] == 1
    # repeatable: same seed, same records
    again = records.posteval_dataset(random_genotype(), theta_n=2, trials_per_duplet=4, seed=5)
    np.testing.assert_array_equal(again["fitness"].values, ds["fitness"].values)


def test_missing_or_corrupt_selection_names_the_file(tmp_path, capsys):
    missing = tmp_path / "selection.nc"
    assert main(["posteval", "--selection", str(missing), "--out", str(tmp_path / "p.nc")]) == 1
    assert str(missing) in capsys.readouterr().err
    missing.write_bytes(b"\x89HDF broken")
    assert main(["snapshots", "--selection", str(missing), "--out", str(tmp_path / "s.nc")]) == 1
    assert str(missing) in capsys.readouterr().err
    assert not (tmp_path / "p.nc").exists() and not (tmp_path / "s.nc").exists()


@pytest.fixture(scope="module")
def snapshots(selection_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("snap") / "snapshots.nc"
    assert main(["snapshots", "--selection", str(selection_path), "--out", str(out), "--theta-n", "2",
                 "--trials-per-duplet", "2", "--seed", "8"]) == 0
    return out


def test_snapshots_dataset(snapshots):
    ds = io.open_dataset(snapshots)
    assert ds.attrs["n_recorded"] == 6
    kinds = [str(e) for e in ds["example"].values]
    assert ds.attrs["success_found"] == int("success" in kinds)
    assert ds.attrs["failure_found"] == int("failure" in kinds)
    assert ds.attrs["n_recorded_success"] == 0 or "success" in kinds
    assert ds["phase_step"].dims == ("trial", "phase") and list(ds["phase"].values) == list(posteval.SNAPSHOT_PHASES)
    for i, kind in enumerate(kinds):
        assert (ds["gripper"].values[i] >= 0) == (kind == "success")
        if bool(ds["phases_detected"].values[i]):
            assert kind == "success"
            steps = ds["phase_step"].values[i]
            assert steps[0] == 0 and steps[-1] == int(ds["end_step"].values[i]) and np.all(np.diff(steps) >= 0)
        else:
            assert ds["phase_step"].values[i].tolist() == posteval.snapshot_steps(int(ds["end_step"].values[i])).tolist()


def test_phase_snapshot_steps_from_labels():
    # starting 0-9, RA 10-29, gripping 30-39, grip 40, then outside the trial
    labels = np.array([0] * 10 + [1] * 20 + [2] * 10 + [3] + [-1] * 5, np.int8)
    assert posteval.phase_snapshot_steps(labels, 40).tolist() == [0, 5, 20, 35, 40]
    # an RA-skipping trial has no RA snapshot: the caller falls back to fixed fractions
    assert posteval.phase_snapshot_steps(np.array([0] * 30 + [2] * 10 + [3], np.int8), 40) is None


def test_detected_phases_of_a_recorded_trial():
    # Robots 50 cm apart closing in (near, < 35 cm, from step 20); L weaves left-right for steps 20-39
    # (+-100 degree/s), then heads straight at R until it grips at step 50.
    steps, dt = 51, 0.2
    pos = np.zeros((steps, 2, 2))
    x = np.linspace(25.0, 6.0, steps)
    pos[:, 0, 0], pos[:, 1, 0] = -x, x
    heading = np.zeros((steps, 2))
    heading[:, 1] = 180.0
    heading[20:40, 0] = np.where((np.arange(20, 40) // 2) % 2 == 0, 20.0, -20.0)
    ph = behaviour.detected_phases(pos, heading, end_step=50, gripper=0, dt=dt)
    assert not ph.ra_skipped and ph.t_ra == 20 and 40 <= ph.t_gp <= 42 and ph.labels[50] == 3
    st = posteval.phase_snapshot_steps(ph.labels, 50)
    assert st[0] == 0 and st[1] < ph.t_ra <= st[2] < ph.t_gp <= st[3] < st[4] == 50


def _fake_snapshots(kinds):
    """Hand-made recorded trials, built from the snapshots contract: robots driving towards each other."""
    steps = 41
    n = len(kinds)
    pos = np.zeros((n, steps, 2, 2), np.float32)
    x = np.linspace(13, 6, steps)
    pos[:, :, 0, 0], pos[:, :, 1, 0] = -x, x
    end = np.array([40 if k == "success" else 25 for k in kinds], np.int32)
    collision = np.zeros((n, steps), bool)
    collision[:, 25] = [k == "failure" for k in kinds]
    return contracts.SNAPSHOTS.build(
        pos=pos, heading=np.tile(np.array([0.0, 180.0], np.float32), (n, steps, 1)), aperture=np.ones((n, steps, 2)),
        collision=collision, gripper=[0 if k == "success" else -1 for k in kinds], end_step=end,
        n_collisions=[0 if k == "success" else 1 for k in kinds],
        phase_step=np.stack([posteval.snapshot_steps(e) for e in end]).reshape(n, len(posteval.SNAPSHOT_PHASES)),
        example=kinds, alpha=[45.0] * n, beta=[90.0] * n, distance=[26.0] * n, robot=["L", "R"], xy=["x", "y"],
        phase=list(posteval.SNAPSHOT_PHASES), other_sizes=1,
        attrs={"n_recorded": 10, "n_recorded_success": int("success" in kinds)},
    )


def _text_of(fig):
    texts = list(fig.texts) + [t for ax in fig.axes for t in ax.texts]
    title = fig._suptitle.get_text() if fig._suptitle else ""
    return " ".join(t.get_text() for t in texts) + " " + title


def test_fig3_says_when_no_success_was_found():
    from sbotlab.plots import trial

    fig = trial.plot_snapshots(_fake_snapshots(["failure"]))
    assert "No successful trial" in _text_of(fig)
    fig = trial.plot_snapshots(_fake_snapshots(["success", "failure"]))
    assert "No successful" not in _text_of(fig) and len(fig.axes) == 5
    fig = trial.plot_snapshots_failure(_fake_snapshots(["success"]))
    assert "No failed trial" in _text_of(fig)
    fig = trial.plot_snapshots(_fake_snapshots(["failure"]).isel(trial=slice(0, 0)))
    assert "No successful trial" in _text_of(fig)


def test_fig3_names_phases_only_when_detected():
    from sbotlab.plots import trial

    snap = _fake_snapshots(["success"])
    titles = lambda fig: [ax.get_title(loc="left") for ax in fig.axes]
    assert "(c) role allocation phase" not in " ".join(titles(trial.plot_snapshots(snap)))
    snap["phases_detected"] = ("trial", np.array([True]))
    fig = trial.plot_snapshots(snap)
    assert "(c) role allocation phase" in " ".join(titles(fig)) and "detected" in _text_of(fig)


def test_gifs_are_written_atomically(tmp_path):
    from sbotlab.plots import trial
    from sbotlab.plots.common import save_animation

    snap = _fake_snapshots(["success", "failure"])
    path = save_animation(trial.animate_trial(snap, "success", step_stride=10, fps=2), tmp_path / "ok.gif")
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames > 3
    missing = save_animation(trial.animate_trial_success(_fake_snapshots(["failure"])), tmp_path / "none.gif")
    with Image.open(missing) as im:
        assert im.n_frames == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["none.gif", "ok.gif"]  # no temporary left


def test_fig4_and_heatmaps_from_hand_made_records(tmp_path):
    from sbotlab.plots import posteval as pplots

    ds = synthetic_posteval()
    assert ds["role_ratio"].values[ds["symmetric"].values].max() < 1.0
    assert np.isnan(ds["role_ratio"].values[2])
    fig = pplots.plot_role_ratio(ds, {"scale": "test"})
    assert len(fig.axes) == 1
    assert "1 undefined" in " ".join(t.get_text() for t in fig.axes[0].texts)
    assert "fallback" in _text_of(fig)
    fig = pplots.plot_success_rate(ds, {"scale": "test"})
    assert len(fig.axes) == 1 and "undefined" not in " ".join(t.get_text() for t in fig.axes[0].texts)
    fig = pplots.plot_heatmaps(ds)
    assert "n/a" in [t.get_text() for t in fig.axes[0].texts + fig.axes[1].texts]
    # the figure command writes PNG + PDF from a dataset file
    io.write_dataset(ds, tmp_path / "posteval.nc")
    for figure_id in ("fig4a", "fig4b"):
        written = figures.make_figure(figure_id, [tmp_path / "posteval.nc"], tmp_path / f"{figure_id}.png")
        assert sorted(p.suffix for p in written) == [".pdf", ".png"]
        for p in written:
            assert_figure(p)


def test_fig4_with_no_success_at_all():
    from sbotlab.plots import posteval as pplots

    ds = synthetic_posteval(no_success=range(36))
    assert np.all(np.isnan(ds["role_ratio"].values))
    fig = pplots.plot_role_ratio(ds)
    assert "undefined:\nno success" in " ".join(t.get_text() for t in fig.axes[0].texts)


@pytest.mark.slow
def test_posteval_outputs_e2e(e2e_root):
    cfg = io.dataset_config(io.open_dataset(e2e_root / "data/test/selection.nc"))["posteval"]
    ds = contracts.load_posteval(e2e_root / "data/test/posteval.nc")
    assert ds.sizes["duplet"] == 36 and ds.sizes["trial"] == cfg["trials_per_duplet"]
    assert int(ds["symmetric"].sum()) == 8
    assert ds.attrs["seed"] == cfg["seed"]
    np.testing.assert_array_equal(ds["success"].values, ds["gripper"].values >= 0)
    # the role ratio, counted here trial by trial: the larger share of the two robots among the grips
    for d in range(ds.sizes["duplet"]):
        grips = [int(g) for g, s in zip(ds["gripper"].values[d], ds["success"].values[d]) if s]
        expected = max(grips.count(0), grips.count(1)) / len(grips) if grips else np.nan
        np.testing.assert_allclose(ds["role_ratio"].values[d], expected, err_msg=f"duplet {d}")
    snap = io.open_dataset(e2e_root / "data/test/snapshots.nc")
    kept = [str(e) for e in snap["example"].values]
    n_success = snap.attrs["n_recorded_success"]
    # a successful (failed) example is kept exactly when one of the recorded trials succeeded (failed)
    assert snap.attrs["success_found"] == int(n_success > 0) == int("success" in kept)
    assert snap.attrs["failure_found"] == int(n_success < snap.attrs["n_recorded"]) == int("failure" in kept)
    assert snap.sizes["trial"] == len(kept) >= 1
    np.testing.assert_array_equal(snap["gripper"].values >= 0, np.array(kept) == "success")
    fig_dir = e2e_root / "figures/test"
    for name in ("fig4a", "fig4b", "sbotlab-posteval-heatmaps", "fig3", "sbotlab-snapshots-failure"):
        for ext in ("png", "pdf"):
            assert_figure(fig_dir / f"{name}.{ext}")
    for example in ("success", "failure"):
        with Image.open(fig_dir / f"sbotlab-trial-{example}.gif") as im:
            assert im.format == "GIF"
