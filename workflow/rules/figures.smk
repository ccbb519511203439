# Stage 'figures': every figure of sbotlab.plots.figures.FIGURES, by its ID: the
# paper's (fig3, fig4a, fig4b, fig5) and ours (sbotlab-<name>).  A still figure
# is figures/<scale>/<ID>.png with a PDF beside it (rule `figure`), an
# animation figures/<scale>/<ID>.gif (rule `animation`); both run
# `sbotlab figure ID DATASET... --out PATH` on the datasets the table names.
# A new figure is a row of that table: no change here.  The table is read
# without importing any plotting library (figure_datasets: common.smk).


rule figure:
    input:
        figure_datasets,
    output:
        png=f"{FIGURES}/{{figure}}.png",
        pdf=f"{FIGURES}/{{figure}}.pdf",
    log:
        f"{LOGS}/figures/{{figure}}.log",
    benchmark:
        f"{BENCH}/figures/{{figure}}.tsv"
    params:
        **COMMON,
    wildcard_constraints:
        figure="|".join(_figures.ids(animations=False)),
    threads: 1
    conda:
        conda_env
    resources:
        runtime=10,
        mem_mb=2000,
    shell:
        "{params.sbotlab} figure {wildcards.figure} {input} --out {output.png} "
        "--workflow-config {params.config_json} > {log} 2>&1"


rule animation:
    input:
        figure_datasets,
    output:
        f"{FIGURES}/{{figure}}.gif",
    log:
        f"{LOGS}/figures/{{figure}}.log",
    benchmark:
        f"{BENCH}/figures/{{figure}}.tsv"
    params:
        **COMMON,
    wildcard_constraints:
        figure="|".join(_figures.ids(animations=True)),
    threads: 1
    conda:
        conda_env
    resources:
        runtime=10,
        mem_mb=2000,
    shell:
        "{params.sbotlab} figure {wildcards.figure} {input} --out {output} "
        "--workflow-config {params.config_json} > {log} 2>&1"


# Every figure whose datasets this build makes: all of them, unless it analyses the reference controller
# (no evolution, no selection pool: its selection.nc holds the one controller).
_MADE = {Path(f).name for f in every_named_file() if f.startswith(f"{DATA}/")} - (
    {"selection.nc"} if CHOSEN == "reference" else set())
FIGURES_MADE = [f for f in _figures.ids() if all(Path(p).name in _MADE for p in _figures.dataset_paths(f, DATA))]
ALL_TARGETS += [f"{FIGURES}/{name}" for figure in FIGURES_MADE for name in _figures.output_files(figure)]
