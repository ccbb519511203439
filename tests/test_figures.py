"""The figure table (sbotlab.plots.figures.FIGURES): the plotting convention, the IDs as file names, the figure
map (docs/figures.md), the ``sbotlab figure`` command, and the files the workflow writes."""
from __future__ import annotations

import inspect
import re

import matplotlib.pyplot as plt
import pytest
from matplotlib.figure import Figure
from PIL import Image

from conftest import REPO, assert_figure
from sbotlab import cli
from sbotlab.data import io
from sbotlab.plots import figures
from sbotlab.plots.common import Animation

# Coordinates a fixture needs beyond Contract.build's fill-ins: the labels the plots select by.
FIXTURE_VALUES = {
    "snapshots": {"example": ["success", "failure"]},
    "phases": {"role": ["gripper", "grippee"], "group": ["asymmetric", "symmetric", "all"],
               "outcome": ["success", "failure"]},
    "robot_tests": {"example": ["I1", "I2"]},
    "scalability": {"example": ["structure", "failure"], "n_robots": [2, 3, 4]},
    "variants_summary": {"component": ["motor", "sensor", "initial"]},
}


def fixture(contract):
    """A small dataset that meets ``contract`` (two robots in the plane, three of everything else)."""
    return contract.build(sizes={"robot": 2, "xy": 2}, other_sizes=3, **FIXTURE_VALUES.get(contract.name, {}))


@pytest.mark.parametrize("figure_id", list(figures.FIGURES))
def test_every_figure_follows_the_convention(figure_id):
    spec = figures.FIGURES[figure_id]
    fn = cli.resolve(spec.plot)
    prefix = "animate_" if spec.is_animation else "plot_"
    assert fn.__name__.startswith(prefix), f"{figure_id}: {spec.plot} is not a {prefix}* function"
    params = list(inspect.signature(fn).parameters)
    assert len(params) == len(spec.datasets) + 1 and params[-1] == "config", f"{figure_id}: {params}"
    drawn = figures.draw(figure_id, [fixture(c) for c in spec.datasets], {"scale": "test"})
    try:
        assert isinstance(drawn, Animation if spec.is_animation else Figure), f"{figure_id} drew {type(drawn)}"
        if spec.is_animation:
            assert isinstance(drawn.figure, Figure) and len(drawn.frames) >= 1
    finally:
        plt.close("all")


def test_ids_are_the_file_names():
    for figure_id, spec in figures.FIGURES.items():
        assert re.fullmatch(r"fig\d+[a-z]?|sbotlab-[a-z0-9]+(-[a-z0-9]+)*", figure_id), figure_id
        # paper IDs for the paper's figures; sbotlab-<name> for the Table 1 comparison and our own
        assert figure_id.startswith("fig") == spec.paper.startswith("Fig."), figure_id
        assert {f.rsplit(".", 1)[0] for f in figures.output_files(figure_id)} == {figure_id}
        assert spec.help and spec.datasets
    assert figures.output_files("fig4a") == ["fig4a.png", "fig4a.pdf"]
    assert figures.output_files("sbotlab-trial-success") == ["sbotlab-trial-success.gif"]
    assert figures.dataset_paths("sbotlab-variants-noise", "data/test") == ["data/test/variants_summary.nc"]
    assert set(figures.ids(animations=True)) | set(figures.ids(animations=False)) == set(figures.FIGURES)
    with pytest.raises(KeyError, match="fig4a"):
        figures.spec("fig4")


def _figure_map() -> list[list[str]]:
    """The rows of the figure map in docs/figures.md, as lists of cells (backticks removed)."""
    text = (REPO / "docs" / "figures.md").read_text()
    section = text.split("## Figure map", 1)[1].split("\n## ", 1)[0]
    lines = [ln for ln in section.splitlines() if ln.startswith("|")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    assert header == ["paper", "ID", "dataset", "analysis", "plot function", "rule", "output"], header
    return [[c.strip().replace("`", "") for c in ln.strip().strip("|").split("|")] for ln in lines[2:]]


def test_the_figure_map_is_the_table():
    rows = _figure_map()
    mapped = {row[1]: row for row in rows if row[1] != "-"}
    assert len(mapped) == len([r for r in rows if r[1] != "-"]), "an ID appears twice in the figure map"
    assert list(mapped) == list(figures.FIGURES), "the figure map and sbotlab.plots.figures.FIGURES differ"
    for figure_id, (paper, _, dataset, analysis, plot, rule, output) in mapped.items():
        spec = figures.FIGURES[figure_id]
        assert paper == (spec.paper or "-"), figure_id
        assert dataset == ", ".join(c.path for c in spec.datasets), figure_id
        assert plot == spec.plot.replace(":", "."), figure_id
        assert rule == figures.rule_name(figure_id), figure_id
        assert output == ", ".join(figures.output_files(figure_id)), figure_id
        module, _, name = analysis.rpartition(".")
        function = cli.resolve(f"{module}:{name}")
        # the module that defines it, not one that imports it: the map is the way to the code
        assert callable(function) and function.__module__ == module, f"{figure_id}: {analysis}"
    for row in rows:  # figures drawn only in the book: their function exists
        if row[1] == "-":
            module, _, name = row[4].rpartition(".")
            assert callable(cli.resolve(f"{module}:{name}")), row


def test_the_figure_map_covers_every_paper_figure_and_table():
    papers = {p.strip() for row in _figure_map() for p in row[0].split(",")}
    assert {"Fig. 3", "Fig. 4a", "Fig. 4b", "Fig. 5", "Table 1"} <= papers


def test_figure_list_names_every_id_with_its_datasets(capsys):
    assert cli.main(["figure", "list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [ln.split(":")[0] for ln in lines] == list(figures.FIGURES)
    assert "fig4b: posteval.nc: " in "\n".join(lines)


def test_figure_command_writes_png_pdf_and_gif(tmp_path, capsys):
    from sbotlab.data import contracts

    sweep = io.write_dataset(fixture(contracts.NOISE_SWEEP), tmp_path / "noise_sweep.nc")
    assert cli.main(["figure", "fig5", str(sweep), "--out", str(tmp_path / "out" / "fig5.png")]) == 0
    for ext in ("png", "pdf"):
        assert_figure(tmp_path / "out" / f"fig5.{ext}")
    snap = io.write_dataset(fixture(contracts.SNAPSHOTS), tmp_path / "snapshots.nc")
    gif = tmp_path / "out" / "sbotlab-trial-success.gif"
    assert cli.main(["figure", "sbotlab-trial-success", str(snap), "--out", str(gif)]) == 0
    with Image.open(gif) as im:
        assert im.format == "GIF"
    assert "wrote" in capsys.readouterr().out
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "fig5.pdf", "fig5.png", "sbotlab-trial-success.gif"]  # no temporary file left


def test_one_command_draws_the_figures_of_one_dataset_as_each_alone(tmp_path, capsys):
    """``ID,ID... --out-dir``, as the workflow's figures_<dataset> jobs run it: every figure of the group, each
    under its ID, byte for byte the file the command draws for that ID alone."""
    from sbotlab.data import contracts

    snap = io.write_dataset(fixture(contracts.SNAPSHOTS), tmp_path / "snapshots.nc")
    group = figures.groups()["snapshots"]
    assert {"fig3", "sbotlab-trial-success"} <= set(group)
    assert cli.main(["figure", ",".join(group), str(snap), "--out-dir", str(tmp_path / "together")]) == 0
    for figure_id in group:
        alone = tmp_path / "alone" / figure_id
        assert cli.main(["figure", figure_id, str(snap), "--out-dir", str(alone)]) == 0
        for name in figures.output_files(figure_id):
            assert (tmp_path / "together" / name).read_bytes() == (alone / name).read_bytes(), name
    assert sorted(p.name for p in (tmp_path / "together").iterdir()) == sorted(
        name for figure_id in group for name in figures.output_files(figure_id))
    capsys.readouterr()


def test_the_groups_are_the_table_by_dataset():
    groups = figures.groups()
    assert sorted(i for members in groups.values() for i in members) == sorted(figures.FIGURES)
    for name, members in groups.items():
        assert all(figures.FIGURES[i].datasets == figures.FIGURES[members[0]].datasets for i in members), name
        assert all(figures.rule_name(i) == f"figures_{name}" for i in members)
    assert groups["posteval"] == ["fig4a", "fig4b", "sbotlab-posteval-heatmaps"]
    assert figures.rule_name("fig5") == "figures_noise_sweep"


@pytest.mark.parametrize("argv, message", [
    (["figure", "fig4", "p.nc", "--out", "f.png"], "unknown figure 'fig4'"),
    (["figure", "fig4a", "p.nc", "q.nc", "--out", "f.png"], "takes 1 dataset(s) (posteval.nc), got 2"),
    (["figure", "fig4a", "p.nc", "--out", "f.gif"], "--out must end in .png"),
    (["figure", "sbotlab-trial-success", "s.nc", "--out", "f.png"], "--out must end in .gif"),
    (["figure", "fig4a", "--out", "f.png"], "give the input dataset(s) and --out"),
    (["figure", "fig4a,fig4b", "p.nc", "--out", "f.png"], "several IDs are written with --out-dir"),
    (["figure", "fig4a,fig5", "p.nc", "--out-dir", "f"], "'fig4a' and 'fig5' are drawn from different datasets"),
    (["figure", "fig4a,fig4a", "p.nc", "--out-dir", "f"], "names a figure twice"),
    (["figure", "fig4a,fig4", "p.nc", "--out-dir", "f"], "unknown figure 'fig4'"),
])
def test_figure_command_usage_errors(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_figure_command_names_a_missing_or_wrong_dataset(tmp_path, capsys):
    from sbotlab.data import contracts

    missing = tmp_path / "posteval.nc"
    assert cli.main(["figure", "fig4a", str(missing), "--out", str(tmp_path / "f.png")]) == 1
    assert str(missing) in capsys.readouterr().err
    wrong = io.write_dataset(fixture(contracts.SELECTION), tmp_path / "selection.nc")
    assert cli.main(["figure", "fig4a", str(wrong), "--out", str(tmp_path / "f.png")]) == 1
    err = capsys.readouterr().err
    assert str(wrong) in err and "posteval" in err
    assert not list(tmp_path.glob("f.*"))


@pytest.mark.slow
def test_the_workflow_writes_one_file_set_per_id(e2e_root):
    """The test-scale build's figures/ holds exactly the table's files: each ID is a file stem there; and the
    N-robot study's folder (the test scale evolves for three robots) its animated example."""
    folder = e2e_root / "figures" / "test"
    written = {p.name for p in folder.iterdir() if not p.name.startswith(".")}
    expected = {name for figure_id in figures.FIGURES for name in figures.output_files(figure_id)}
    assert written == expected | {"swarm"}
    assert sorted(p.relative_to(folder).as_posix() for p in (folder / "swarm").rglob("*") if p.is_file()) == [
        "swarm/n3/sbotlab-scalability-structure.gif"]
    for group in figures.groups():  # one job per dataset
        log = e2e_root / "logs" / "test" / "figures" / f"{group}.log"
        bench = e2e_root / "benchmarks" / "test" / "figures" / f"{group}.tsv"
        assert log.exists() and bench.exists(), group
    assert "wrote" in (e2e_root / "logs" / "test" / "figures" / "swarm" / "n3" / "figures.log").read_text()


def test_the_style_is_seaborn_s_colourblind_whitegrid_theme():
    """The palette and theme written out in sbotlab.plots.common are what seaborn itself sets (all but the
    default colour map, which every figure names): update them with seaborn, or this fails."""
    import matplotlib as mpl
    import seaborn as sns

    from sbotlab.plots import common

    assert [tuple(c) for c in sns.color_palette("colorblind")] == common.PALETTE
    with mpl.rc_context():
        mpl.rcdefaults()
        sns.set_theme(context="notebook", style="whitegrid", palette=common.PALETTE)
        want = dict(mpl.rcParams)
    with mpl.rc_context():
        mpl.rcdefaults()
        mpl.rcParams.update(common.THEME)
        got = dict(mpl.rcParams)
    assert want.pop("image.cmap") == "rocket" and got.pop("image.cmap") == mpl.rcParamsDefault["image.cmap"]
    assert got == want, {k: (got[k], want[k]) for k in want if got[k] != want[k]}


def test_no_plot_uses_the_default_colour_map():
    """The theme keeps matplotlib's default colour map where seaborn's is "rocket": so every image names one."""
    for path in (REPO / "sbotlab" / "plots").glob("*.py"):
        for call in re.findall(r"\.(?:imshow|pcolormesh|matshow|contourf?)\((.*?)\)\n", path.read_text(), re.S):
            assert "cmap=" in call, f"{path.name}: an image without cmap= would show in another colour map"


def test_a_figure_job_imports_neither_jax_nor_seaborn_nor_scipy_stats():
    """The figure code's import cost: seaborn pulled in scipy.stats, about a second of each figure job, and
    JAX (for WorldParams, now in the JAX-free sbotlab.engine.params) about 1.5 s more."""
    import subprocess
    import sys

    plot_modules = sorted({spec.plot.partition(':')[0] for spec in figures.FIGURES.values()})
    code = (f"import sys, sbotlab.plots.figures, sbotlab.plots.common, {', '.join(plot_modules)}; "
            "print(sorted(m for m in ('jax', 'seaborn', 'scipy.stats') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=REPO)
    assert out.stdout.strip() == "[]", out.stdout
