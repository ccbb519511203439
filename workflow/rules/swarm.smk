# Stage 'swarm': the controller evolved for N robots (chapter "Evolved for N robots").  For each N of
# config swarm_evolution.n_robots, into data/<scale>/swarm/n<N>/: evolution (`sbotlab evolve
# --n-robots N`, section evolution's GA with swarm_evolution's runs and generations), selection on
# N-robot trials (`sbotlab swarm-select`), then the scalability stage's test of the chosen
# controller, as for the cloned two-robot one, and its animated example.  Each N has its own
# resolved config (data/<scale>/swarm/n<N>/config.json), embedded in its datasets.
SWARM = config["swarm_evolution"]
SDATA = f"{DATA}/swarm/n{{n}}"  # book_dag.swarm_dir
SLOGS = f"{LOGS}/swarm/n{{n}}"
SBENCH = f"{BENCH}/swarm/n{{n}}"
SWARM_CONFIGS = {n: swarm_config(config, n) for n in SWARM_N}
SWARM_FIGURES = ["sbotlab-scalability-structure"]  # the animated example of the evolved controller
SWARM_SELECTION_KEYS = ("first_generation", "stride", "repeats", "seed")  # what swarm-select reads of the section
for _n, _cfg in SWARM_CONFIGS.items():
    PROVENANCE_FILES[f"{DATA}/swarm/n{_n}/config.json"] = json.dumps(_cfg, indent=2, sort_keys=True)


wildcard_constraints:
    n="|".join(map(str, SWARM_N)) if SWARM_N else "(?!)",


rule swarm_evolve:
    output:
        f"{SDATA}/runs/run{{seed}}.nc",
    log:
        f"{SLOGS}/evolve/run{{seed}}.log",
    benchmark:
        f"{SBENCH}/evolve/run{{seed}}.tsv"
    params:
        sbotlab=SBOTLAB,
        config_json=swarm_config_json,
        settings=lambda wc: run_settings(swarm_cfg(wc)["evolution"]),
        checkpoint=lambda wc: f"{DATA}/swarm/n{wc.n}/checkpoints/run{wc.seed}-{swarm_checkpoint_tag(swarm_cfg(wc), wc.n)}.nc",
    wildcard_constraints:
        seed=r"\d+",
    threads: 1
    conda:
        conda_env
    resources:
        runtime=lambda wc: job_runtime_minutes("swarm_evolve", swarm_cfg(wc)),
        mem_mb=2000,
    shell:
        "{params.sbotlab} evolve --n-robots {wildcards.n} --seed {wildcards.seed} --out {output} "
        "--checkpoint {params.checkpoint} --no-progress --workflow-config {params.config_json} > {log} 2>&1"


use rule evolution_combined as swarm_evolution_combined with:
    input:
        lambda wc: [f"{DATA}/swarm/n{wc.n}/runs/run{s}.nc" for s in range(1, int(SWARM["runs"]) + 1)],
    output:
        f"{SDATA}/evolution.nc",
    log:
        f"{SLOGS}/evolution_combined.log",
    benchmark:
        f"{SBENCH}/evolution_combined.tsv"
    params:
        sbotlab=SBOTLAB,
        config_json=swarm_config_json,


rule swarm_select:
    input:
        evolution=f"{SDATA}/evolution.nc",
    output:
        f"{SDATA}/swarm_selection.nc",
    log:
        f"{SLOGS}/swarm_select.log",
    benchmark:
        f"{SBENCH}/swarm_select.tsv"
    params:
        sbotlab=SBOTLAB,
        config_json=swarm_config_json,
        settings=lambda wc: settings(swarm_evolution={k: SWARM[k] for k in SWARM_SELECTION_KEYS},
                                     evolution={k: swarm_cfg(wc)["evolution"][k] for k in ("theta_n", "noise_scale")}),
    threads: 1
    conda:
        conda_env
    resources:
        runtime=lambda wc: job_runtime_minutes("swarm_select", swarm_cfg(wc)),
        mem_mb=3000,
    shell:
        "{params.sbotlab} swarm-select --evolution {input.evolution} --out {output} "
        "--workflow-config {params.config_json} > {log} 2>&1"


use rule scalability as swarm_scalability with:
    input:
        selection=f"{SDATA}/swarm_selection.nc",
    output:
        f"{SDATA}/scalability.nc",
    log:
        f"{SLOGS}/scalability.log",
    benchmark:
        f"{SBENCH}/scalability.tsv"
    params:
        sbotlab=SBOTLAB,
        config_json=swarm_config_json,
        settings=settings(scalability=SCALABILITY, robot_tests={"time_cap": config["robot_tests"]["time_cap"]}),


# The animated trials of the evolved controller, drawn as the cloned controller's are (rule figures_scalability),
# in one job.
use rule figures_scalability as swarm_figures with:
    input:
        f"{SDATA}/scalability.nc",
    output:
        [f"{FIGURES}/swarm/n{{n}}/{name}" for figure in SWARM_FIGURES for name in _figures.output_files(figure)],
    log:
        f"{LOGS}/figures/swarm/n{{n}}/figures.log",
    benchmark:
        f"{BENCH}/figures/swarm/n{{n}}/figures.tsv"
    params:
        sbotlab=SBOTLAB,
        config_json=swarm_config_json,
        ids=",".join(SWARM_FIGURES),
        out_dir=figure_folder,


ALL_TARGETS += [f"{DATA}/swarm/n{n}/scalability.nc" for n in SWARM_N]
ALL_TARGETS += [f"{FIGURES}/swarm/n{n}/{name}" for n in SWARM_N for figure in SWARM_FIGURES
                for name in _figures.output_files(figure)]
