# Stage 'figures': every figure of sbotlab.plots.figures.FIGURES, by its ID: the
# paper's (fig3, fig4a, fig4b, fig5) and ours (sbotlab-<name>).  A still figure
# is figures/<scale>/<ID>.png with a PDF beside it, an animation
# figures/<scale>/<ID>.gif.  The figures of one dataset are one job, rule
# figures_<dataset> (figures.groups()): `sbotlab figure ID,ID... DATASET
# --out-dir FOLDER` pays its imports and reads the dataset once for all of them.
# A new figure is a row of that table: no change here.  The table is read
# without importing any plotting library.


def figure_folder(wildcards, output):
    """The folder a figure job writes its figures into: that of its outputs."""
    return str(Path(output[0]).parent)


for _group, _ids in _figures.groups().items():

    rule:
        name:
            f"{_figures.RULE_PREFIX}{_group}"
        input:
            _figures.dataset_paths(_ids[0], DATA),
        output:
            [f"{FIGURES}/{name}" for figure in _ids for name in _figures.output_files(figure)],
        log:
            f"{LOGS}/figures/{_group}.log",
        benchmark:
            f"{BENCH}/figures/{_group}.tsv"
        params:
            **COMMON,
            ids=",".join(_ids),
            out_dir=figure_folder,
        threads: 1
        conda:
            conda_env
        resources:
            runtime=10,
            mem_mb=2000,
        shell:
            "{params.sbotlab} figure {params.ids} {input} --out-dir {params.out_dir} "
            "--workflow-config {params.config_json} > {log} 2>&1"


# Every figure whose datasets this build makes: all of them, unless it analyses the reference controller
# (no evolution, no selection pool: its selection.nc holds the one controller).
_MADE = {Path(f).name for f in every_named_file() if f.startswith(f"{DATA}/")} - (
    {"selection.nc"} if CHOSEN == "reference" else set())
FIGURES_MADE = [f for f in _figures.ids() if all(Path(p).name in _MADE for p in _figures.dataset_paths(f, DATA))]
ALL_TARGETS += [f"{FIGURES}/{name}" for figure in FIGURES_MADE for name in _figures.output_files(figure)]
