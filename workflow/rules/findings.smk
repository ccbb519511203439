# Stage 'findings' (section 6.2 read across runs; chapter "What sets the role"):
# every run's best genotype at several generations post-evaluated, swept over
# noise and traced (run_findings), and the chosen and each run's last best
# controller on a grid of start conditions with noise off and on (role_map).
# Analysing the reference controller (chosen: reference), there are no runs:
# the role map maps the chosen controller alone, and run_findings does not run.
RUN_FINDINGS = config["run_findings"]
ROLE_MAP = config["role_map"]
# The runs' last best controllers, where this build evolved them.
RUNS_OF_THIS_BUILD = {"evolution": f"{DATA}/evolution.nc"} if CHOSEN == "evolved" else {}


if CHOSEN == "evolved":

    rule run_findings:
        input:
            evolution=f"{DATA}/evolution.nc",
        output:
            f"{DATA}/run_findings.nc",
        log:
            f"{LOGS}/run_findings.log",
        benchmark:
            f"{BENCH}/run_findings.tsv"
        params:
            **COMMON,
            settings=settings(run_findings=RUN_FINDINGS, posteval={k: POSTEVAL[k] for k in ("theta_n", "max_collisions")}),
        threads: 1
        conda:
            conda_env
        resources:
            runtime=job_runtime_minutes("run_findings", config),
            mem_mb=4000,
        shell:
            "{params.sbotlab} run-findings --evolution {input.evolution} --out {output} "
            "--workflow-config {params.config_json} > {log} 2>&1"


rule role_map:
    input:
        selection=f"{DATA}/selection.nc",
        **RUNS_OF_THIS_BUILD,
    output:
        f"{DATA}/role_map.nc",
    log:
        f"{LOGS}/role_map.log",
    benchmark:
        f"{BENCH}/role_map.tsv"
    params:
        **COMMON,
        settings=settings(role_map=ROLE_MAP, posteval={k: POSTEVAL[k] for k in ("theta_n", "max_collisions")}),
    threads: 1
    conda:
        conda_env
    resources:
        runtime=job_runtime_minutes("role_map", config),
        mem_mb=4000,
    shell:
        "{params.sbotlab} role-map --selection {input.selection} "
        + ("--evolution {input.evolution} " if RUNS_OF_THIS_BUILD else "")
        + "--out {output} --workflow-config {params.config_json} > {log} 2>&1"


ALL_TARGETS.append(f"{DATA}/role_map.nc")
if CHOSEN == "evolved":
    ALL_TARGETS.append(f"{DATA}/run_findings.nc")
