"""The Jupyter Book: source helpers, notebook execution, and the built HTML at the test scale."""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from sbotlab.book import dag as book_dag, run as book_run, chapter
from sbotlab.data import contracts, io
from sbotlab.tools import reproducibility

from conftest import REPO, copy_worktree, snakemake

FRONT_MATTER = """---
jupytext:
  text_representation:
    extension: .md
    format_name: myst
    format_version: 0.13
kernelspec:
  display_name: Python 3
  language: python
  name: python3
{extra}---
"""

# Figures (PNG images) each chapter must show, when the chapter is in the table of contents.
EXPECTED_FIGURES = {
    "model": 1,  # the geometry
    "evolution": 1,  # fitness curves
    "selection": 1,  # the pool
    "posteval": 3,  # Fig. 4a, Fig. 4b, heat maps
    "roles": 2,  # every run's best controller by generation, the role map
    "trial": 2,  # Fig. 3 snapshots, the GIF
    "noise": 1,  # Fig. 5
    "dynamics": 4,  # durations, example, activations, symmetry
    "sensitivity": 1,  # symmetric noise curves of all variants
    "robot_tests": 2,  # attempts beside Table 1, the profile sweep (and a GIF per recovery found)
    "scalability": 2,  # measures against N, the shapes (and a GIF per example found)
}
# Chapters that reproduce a paper result carry the comparison table.
RESULT_CHAPTERS = ("evolution", "selection", "posteval", "noise", "dynamics", "robot_tests")
# Chapters that exist whatever stages have landed.
CORE_CHAPTERS = ("overview", "model", "reconstruction", "evolution", "performance", "extending")


def notebook(path: Path, body: str, datasets=()) -> Path:
    extra = f"sbotlab:\n  datasets: [{', '.join(datasets)}]\n" if datasets else ""
    path.write_text(FRONT_MATTER.format(extra=extra) + body)
    return path


# ----------------------------------------------------------------- sources


def test_toc_files_lists_every_entry_in_reading_order(tmp_path):
    toc = tmp_path / "_toc.yml"
    toc.write_text(
        "format: jb-book\nroot: intro\nparts:\n  - caption: A\n    chapters:\n      - file: one.md\n"
        "        sections:\n          - file: one_a\n      - file: two\n  - caption: B\n    chapters:\n"
        "      - file: three.ipynb\n      - url: https://example.org\n"
    )
    assert book_dag.toc_files(toc) == ["intro", "one", "one_a", "two", "three"]


def test_front_matter_declares_notebook_and_datasets(tmp_path):
    nb = notebook(tmp_path / "a.md", "# A\n", datasets=("evolution.nc", "posteval.nc"))
    plain = tmp_path / "b.md"
    plain.write_text("# B\n\nno front matter\n")
    assert book_dag.is_notebook(nb) and not book_dag.is_notebook(plain)
    assert book_dag.notebook_datasets(nb) == ["evolution.nc", "posteval.nc"]
    assert book_dag.notebook_datasets(plain) == [] and book_dag.notebook_figures(nb) == []
    bad = notebook(tmp_path / "c.md", "# C\n", datasets=("../secret.nc",))
    with pytest.raises(ValueError, match="datasets"):
        book_dag.notebook_datasets(bad)


def test_chapters_of_the_book_exist_and_are_notebooks():
    pages = book_dag.chapters(REPO / "book")
    for name in CORE_CHAPTERS:
        assert name in pages, f"{name} missing from book/_toc.yml"
    assert pages["reconstruction"] is False  # a plain page, never executed
    for name, is_nb in pages.items():
        if name != "reconstruction":
            assert is_nb, f"book/{name}.md lacks the jupytext front matter, so it would never execute"


def test_chapters_reports_a_missing_file(tmp_path):
    (tmp_path / "_toc.yml").write_text("format: jb-book\nroot: intro\nchapters:\n  - file: gone\n")
    (tmp_path / "intro.md").write_text("# Intro\n")
    with pytest.raises(FileNotFoundError, match="gone"):
        book_dag.chapters(tmp_path)


# ----------------------------------------------------------------- helpers


def test_table_renders_with_the_theme_s_class_and_right_aligned_numbers():
    import pandas as pd

    t = chapter.table(pd.DataFrame({"stage": ["evolution", "noise"], "trial-steps": [2.0e11, 9.75e6],
                                 "core time": [55.4, 0.0027], "jobs": [11, 3]}),
                   formats={"core time": chapter.format_hours})
    html = t._repr_html_()
    assert html.startswith('<table class="table sbotlab-table">')
    assert '<th class="text-right">trial-steps</th>' in html and "<th>stage</th>" in html
    assert '<td class="text-right">200,000,000,000</td>' in html and "e+" not in html
    assert '<td class="text-right">55.4 h</td>' in html and '<td class="text-right">9.7 s</td>' in html
    assert "<td>evolution</td>" in html and "0.0" not in html
    assert t.to_markdown().splitlines()[1] == "|---|---:|---:|---:|"


@pytest.mark.parametrize(("value", "text"), [
    (2e11, "200,000,000,000"), (1234.5, "1,234"), (999.9, "1,000"), (12.345, "12.3"), (0.0432, "0.0432"),
    (0.0, "0"), (7, "7"), (float("nan"), "n/a"), (None, "–"), (True, "yes"),
])
def test_format_number(value, text):
    assert chapter.format_number(value) == text


def test_format_hours_never_says_zero():
    assert chapter.format_hours(0.0001) == "0.36 s"
    assert chapter.format_hours(0.5) == "30 min"
    assert chapter.format_hours(14.5) == "14.5 h"


def test_scorecard_table_links_chapters_and_states_unknown_reasons():
    from sbotlab.book import compare

    rows = [compare.Row("claim a", "4 of 20", "1 of 2", "2 runs", compare.Verdict(compare.NOT_COMPARABLE, "few"),
                        "evolution"),
            compare.Row("claim b", "95 %", "60 %", "36 duplets", compare.Verdict(compare.NOT_REPRODUCED),
                        "posteval", "posteval.html#where-this-build-differs-and-why")]
    html = chapter.ScorecardTable(rows)._repr_html_()
    assert html.count("<tr>") == 3 and '<a href="evolution.html">Evolution</a>' in html
    assert 'class="sbotlab-verdict not-reproduced"' in html and "reason: unknown" in html
    assert 'href="posteval.html#where-this-build-differs-and-why"' in html
    assert html.count("reason: unknown") == 1  # only the row that is not reproduced
    assert "across runs" not in html  # no row reads the runs: no empty column


def test_scorecard_table_shows_the_runs_and_a_measured_mechanism():
    from sbotlab.book import compare

    row = compare.Row("median role ratio, asymmetric starts (Fig. 4b)", "near 100 %", "60 %", "36 duplets",
                      compare.Verdict(compare.NOT_REPRODUCED), "posteval", "posteval.html#where",
                      across_runs="1 of 2 [1 %, 99 %]", measured=compare.ROLES_PAGE)
    html = chapter.ScorecardTable([row])._repr_html_()
    assert "<td>1 of 2 [1 %, 99 %]</td>" in html and "across runs" in html
    assert f'href="{compare.ROLES_PAGE}"' in html and "reason: unknown" not in html
    assert "1 of 2 [1 %, 99 %]" in chapter.ScorecardTable([row]).to_markdown()


def test_dataset_digest_ignores_provenance_time_but_not_data(tmp_path):
    ds = xr.Dataset({"x": ("n", np.arange(5.0))}, attrs={"note": "a"})
    a = io.write_dataset(ds, tmp_path / "a.nc", config={"k": 1}, seed=3)
    b = io.write_dataset(ds, tmp_path / "b.nc", config={"k": 1}, seed=3)
    with xr.open_dataset(a, engine="h5netcdf") as da, xr.open_dataset(b, engine="h5netcdf") as db:
        da.load(), db.load()
    ds2 = ds.copy(deep=True)
    ds2["x"][2] = np.nextafter(2.0, 3.0)  # one bit in one value
    c = io.write_dataset(ds2, tmp_path / "c.nc", config={"k": 1}, seed=3)
    d = io.write_dataset(ds, tmp_path / "d.nc", config={"k": 2}, seed=3)  # another config is another dataset
    assert io.dataset_digest(a) == io.dataset_digest(b)
    assert io.dataset_digest(a) != io.dataset_digest(c)
    assert io.dataset_digest(a) != io.dataset_digest(d)
    # ignoring the config compares the data alone: same data, another config; but never another value
    assert io.dataset_digest(a, ignore_attrs=("config",)) == io.dataset_digest(d, ignore_attrs=("config",))
    assert io.dataset_digest(a, ignore_attrs=("config",)) != io.dataset_digest(c, ignore_attrs=("config",))


def test_benchmark_table_collects_nested_tsvs(tmp_path):
    header = "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"
    (tmp_path / "evolve").mkdir()
    (tmp_path / "evolve" / "run1.tsv").write_text(header + "12.5\t0:00:12\t200\t1\t1\t1\t0\t0\t90\t11.0\n")
    (tmp_path / "posteval.tsv").write_text(header + "3.0\t0:00:03\t150\t1\t1\t1\t0\t0\t90\t2.5\n")
    (tmp_path / "empty.tsv").write_text("")
    t = reproducibility.benchmark_table(tmp_path)
    assert list(t.job) == ["evolve/run1", "posteval"] and list(t.stage) == ["evolve", "posteval"]
    assert t.s.sum() == pytest.approx(15.5)


def test_find_errors_flags_tracebacks(tmp_path):
    (tmp_path / "ok.html").write_text("<p>fine</p>")
    (tmp_path / "bad.html").write_text("<pre>Traceback (most recent call last):\n  File ...</pre>")
    problems = book_run.find_errors(tmp_path)
    assert len(problems) == 1 and "bad.html" in problems[0]


def test_geometry_figure_labels_axes_and_sectors():
    from sbotlab.plots.geometry import plot_geometry
    from sbotlab.engine.world import WorldParams

    fig = plot_geometry(WorldParams())
    try:
        axes = fig.axes
        assert len(axes) == 2
        for ax in axes:
            assert ax.get_xlabel() == "x (cm)" and ax.get_ylabel() == "y (cm)"
        texts = {t.get_text() for t in axes[0].texts}
        assert {f"CAM$_{k}$" for k in range(1, 9)} <= texts
        assert any("11.6 cm" in t for t in texts)  # turret diameter, from the simulator's radius
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)


def test_figures_fit_the_page_with_readable_text():
    import matplotlib.pyplot as plt

    from sbotlab.plots import common
    from sbotlab.plots.geometry import plot_geometry
    from sbotlab.engine.world import WorldParams

    fig, ax = plt.subplots(figsize=(12, 4))
    ax.plot([0, 1], [0, 1])
    fig.text(0.0, -0.05, "a note outside the axes " * 3, fontsize=common.SMALL_PT)
    common.fit_to_page(fig)
    fig.canvas.draw()
    assert fig.get_tightbbox(fig.canvas.get_renderer()).width <= common.PAGE_WIDTH_IN * 1.01
    assert common.min_font_pt(fig) == common.SMALL_PT  # text keeps its size: only the axes shrink
    plt.close(fig)
    fig = plot_geometry(WorldParams())
    common.fit_to_page(fig)
    assert common.min_font_pt(fig) >= common.SMALL_PT
    assert float(common.png_metadata(fig)[common.MIN_FONT_KEY]) >= common.SMALL_PT
    plt.close(fig)


def test_evolution_curves_keep_the_fitness_axis_within_its_range():
    import matplotlib.pyplot as plt

    from sbotlab.plots.evolution import plot_evolution_curves

    gens = np.arange(6)
    evo = contracts.EVOLUTION.build(best_fitness=[[1, 5, 20, 40, 60, 100.0], [0, 0, 1, 2, 3, 4.0]],
                                    reached_F100=[True, False], run=[1, 2], generation=gens, other_sizes=1)
    fig = plot_evolution_curves(evo, {})
    lo, hi = fig.axes[0].get_ylim()
    assert lo == 0.0 and 100.0 < hi <= 150.0
    plt.close(fig)


# ----------------------------------------------------------------- execution


def test_execute_runs_cells_in_the_project_root_and_keeps_stderr_out(tmp_path):
    (tmp_path / "data" / "test").mkdir(parents=True)
    (tmp_path / "data" / "test" / "value.txt").write_text("41")
    src = notebook(
        tmp_path / "nb.md",
        "# T\n\n```{code-cell} ipython3\nimport os, sys\n"
        "v = int(open('data/' + os.environ['SBOTLAB_SCALE'] + '/value.txt').read()) + 1\n"
        "print('answer', v)\nprint('a warning', file=sys.stderr)\n```\n",
    )
    out = tmp_path / "out" / "nb.ipynb"
    log = tmp_path / "log.txt"
    with open(log, "w") as fh:
        book_run.execute(src, out, "test", root=tmp_path, timeout=120, log=fh)
    cells = json.loads(out.read_text())["cells"]
    outputs = [o for c in cells if c["cell_type"] == "code" for o in c["outputs"]]
    assert [o.get("name") for o in outputs] == ["stdout"]
    assert "answer 42" in "".join(outputs[0]["text"])
    assert "a warning" in log.read_text()


@pytest.mark.slow  # a pipeline command in its own process
def test_execute_fails_on_a_raising_cell_and_writes_nothing(tmp_path):
    src = notebook(tmp_path / "bad.md", "# B\n\n```{code-cell} ipython3\nraise ValueError('boom')\n```\n")
    out = tmp_path / "bad.ipynb"
    proc = subprocess.run(
        [sys.executable, "-m", "sbotlab.cli.book", "execute", str(src), str(out), "--scale", "test", "--root", str(tmp_path)],
        cwd=REPO, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 1
    assert "boom" in proc.stderr
    assert not out.exists()


# ----------------------------------------------------------------- the workflow


@pytest.mark.slow
def test_added_notebook_joins_the_dag(tmp_path):
    root = copy_worktree(tmp_path / "repo")
    notebook(root / "book" / "my_question.md", "# My question\n\n```{code-cell} ipython3\n1 + 1\n```\n",
             datasets=("evolution.nc",))
    toc = root / "book" / "_toc.yml"
    toc.write_text(toc.read_text().rstrip("\n") + "\n  - file: my_question\n")
    proc = snakemake(root, "-n", "--config", "scale=test", timeout=300)
    text = proc.stdout + proc.stderr
    blocks = [b for b in re.split(r"\n(?=(?:local)?rule )", text) if "output: book/_executed/test/my_question.ipynb" in b]
    assert len(blocks) == 1, "the added notebook is not a job of the dry run"
    assert blocks[0].split(":", 1)[0].endswith("book_notebook")
    inputs = re.search(r"input: (.*)", blocks[0]).group(1)
    assert "book/my_question.md" in inputs and "data/test/evolution.nc" in inputs
    book_job = [b for b in re.split(r"\n(?=(?:local)?rule )", text) if b.startswith(("rule book:", "localrule book:"))]
    assert book_job and "book/_executed/test/my_question.ipynb" in book_job[0]


def _pages(root: Path):
    return book_dag.chapters(root / "book")


def _html(root: Path) -> Path:
    return root / "book" / "_build" / "test" / "html"


@pytest.mark.slow
def test_every_chapter_rendered(e2e_root):
    html = _html(e2e_root)
    for name in _pages(e2e_root):
        page = html / f"{name}.html"
        assert page.exists(), f"chapter {name} was not rendered"
        text = page.read_text()
        assert "<h1>" in text and len(re.sub(r"<[^>]+>", "", text)) > 500, f"{name}.html looks empty"
        assert "(scale: test)" in text, f"{name}.html does not name the scale"


@pytest.mark.slow
def test_html_holds_every_expected_figure(e2e_root):
    html = _html(e2e_root)
    pages = _pages(e2e_root)
    cfg = json.loads((e2e_root / "data" / "test" / "config.json").read_text())
    scale_words = f"{cfg['evolution']['runs']} runs × {cfg['evolution']['generations']} generations"
    checked = 0
    for name, n_expected in EXPECTED_FIGURES.items():
        if name not in pages:
            continue
        text = (html / f"{name}.html").read_text()
        images = re.findall(r'<img[^>]+src="([^"]+)"', text)
        images = [src for src in images if src.startswith("_images/")]
        assert len(images) >= n_expected, f"{name}.html shows {len(images)} figures, expected {n_expected}"
        for src in images:
            data = (html / src).read_bytes()
            assert data[:8] == b"\x89PNG\r\n\x1a\n" or data[:6] in (b"GIF89a", b"GIF87a"), src
            assert len(data) > 5000, f"{src} is suspiciously small"
        # the scale: once in the page's header, once in each figure's caption
        assert text.count("This build:") == 1, f"{name}.html: the scale header appears more than once"
        captions = re.findall(r"<strong>(?:Figure|Animation)\.</strong>.*?</p>", text, flags=re.S)
        assert len(captions) == len(images), f"{name}.html: {len(images)} figures but {len(captions)} captions"
        for caption in captions:  # Sphinx turns the quote into a typographic one
            assert len(re.findall(r"scale ['‘]", caption)) == 1, f"{name}.html: a caption does not name the scale once"
            assert scale_words in caption, f"{name}.html: a caption does not name the scale: {caption}"
        checked += 1
    assert checked >= 2


def test_figures_in_the_workflow_draw_their_scale_and_the_book_s_do_not():
    """figures/<scale>/ files name their scale inside; in the book the caption does (see scale_in_figures)."""
    from sbotlab.plots import common

    assert common.scale_caption({"scale": "x"}) != ""
    common.scale_in_figures(False)
    try:
        assert common.scale_caption({"scale": "x"}) == ""
    finally:
        common.scale_in_figures(True)


@pytest.mark.slow
def test_no_page_holds_an_error_or_a_traceback(e2e_root):
    html = _html(e2e_root)
    assert book_run.find_errors(html) == []
    for page in html.rglob("*.html"):
        text = page.read_text()
        assert 'class="output stderr' not in text and 'class="output traceback' not in text, page
    for nb in (e2e_root / "book" / "_executed" / "test").glob("*.ipynb"):
        cells = json.loads(nb.read_text())["cells"]
        for cell in cells:
            for out in cell.get("outputs", []):
                assert out["output_type"] != "error", f"{nb.name}: error output"
                assert out.get("name") != "stderr", f"{nb.name}: stderr output"


@pytest.mark.slow
def test_scorecard_page_shows_the_verdicts_computed_from_the_datasets(e2e_root):
    from sbotlab.book import compare

    pages = list(_pages(e2e_root))
    assert pages[:2] == ["overview", "scorecard"], "the scorecard is the first page after the title"
    text = (_html(e2e_root) / "scorecard.html").read_text()
    table = re.search(r'<table class="table sbotlab-table sbotlab-scorecard">.*?</table>', text, flags=re.S)
    assert table, "scorecard.html lacks the scorecard table"
    shown = re.findall(r'<span class="sbotlab-verdict [\w-]+">([^<]+)</span>', table.group(0))
    expected = [r.verdict.status for r in compare.scorecard(e2e_root / "data" / "test")]
    assert shown == expected and len(shown) == 13
    for chapter in ("evolution", "posteval", "noise", "dynamics", "robot_tests", "selection"):
        assert f'href="{chapter}.html"' in table.group(0)
    for name in RESULT_CHAPTERS:
        page = (_html(e2e_root) / f"{name}.html").read_text()
        assert "sbotlab-scorecard" in page, f"{name}.html lacks its scorecard rows"


@pytest.mark.slow
def test_changed_dataset_reexecutes_only_its_chapters(e2e_root, tmp_path):
    root = tmp_path / "copy"
    shutil.copytree(e2e_root, root, symlinks=True)
    proc = snakemake(root, "-n", "--config", "scale=test", timeout=300)
    assert "Nothing to be done" in proc.stdout + proc.stderr
    speed = root / "data" / "test" / "engine_speed.json"
    measured = json.loads(speed.read_text())
    measured["ns_per_trial_step"] *= 2  # a new measurement (Snakemake compares content, not only mtimes)
    speed.write_text(json.dumps(measured))
    proc = snakemake(root, "-n", "--config", "scale=test", timeout=300)
    rerun = set(re.findall(r"output: book/_executed/test/([\w\-]+)\.ipynb", proc.stdout + proc.stderr))
    readers = {n for n, nb in _pages(root).items()
               if nb and "engine_speed.json" in book_dag.notebook_datasets(root / "book" / f"{n}.md")}
    assert readers == {"performance"} and rerun == readers


@pytest.mark.slow
def test_posteval_sample_reruns_bitwise(e2e_root):
    """The performance chapter's claim, checked directly: a sample re-run in its own batch is bitwise equal."""
    check = reproducibility.rerun_posteval_sample(e2e_root / "data/test/posteval.nc",
                                                  e2e_root / "data/test/selection.nc", n_trials=24)
    assert check["n"] == 24 and check["identical"] == 24, check
    text = (_html(e2e_root) / "performance.html").read_text()
    assert re.search(r"Re-run now:</strong> (\d+) of \1 post-evaluation trials reproduced bitwise", text)


def test_a_book_of_fewer_pages_turns_links_to_the_missing_ones_into_words():
    text = "the {doc}`scorecard <scorecard>`, {doc}`roles`, {doc}`the model <model>` and {doc}`/roles`"
    assert book_run.unlink_missing(text, {"scorecard", "roles"}) == (
        "the scorecard, the chapter 'roles', {doc}`the model <model>` and the chapter '/roles'")
    assert book_run.unlink_missing(text, set()) == text
