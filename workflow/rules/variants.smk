# Stage 'variants': the sensitivity study (book/sensitivity.md).  Each entry of
# the config's `variants:` section (sbotlab/settings/variants.py) re-runs evolution,
# selection, post-evaluation, the noise sweep and its breakdown, and the phase
# analysis under its own overrides, into data/<scale>/variants/<name>/.  The
# stage rules are reused as they are (`use rule ... with:`); only paths and
# the variant's settings change.  A variant's world overrides reach every
# evaluation through `sbotlab --world`.  The baseline is the main results.


rule pool_roles:
    input:
        selection=f"{DATA}/selection.nc",
        evolution=f"{DATA}/evolution.nc",
    output:
        f"{DATA}/pool_roles.nc",
    log:
        f"{LOGS}/pool_roles.log",
    benchmark:
        f"{BENCH}/pool_roles.tsv"
    params:
        **COMMON,
        settings=settings(pool_roles=config["pool_roles"], posteval=POSTEVAL),
    threads: 1
    conda:
        conda_env
    resources:
        runtime=job_runtime_minutes("pool_roles", config),
        mem_mb=3000,
    shell:
        "{params.sbotlab} pool-roles --selection {input.selection} --evolution {input.evolution} --out {output} "
        "--workflow-config {params.config_json} > {log} 2>&1"


# Every variant is resolved and validated here, at parse time: a bad name or key stops before any job.
VARIANTS = _variants.resolve(config, validate_variant)
VDATA = f"{DATA}/variants/{{variant}}"
VLOGS = f"{LOGS}/variants/{{variant}}"
VBENCH = f"{BENCH}/variants/{{variant}}"
VARIANT_NAMES = list(VARIANTS)
BATCHED_VARIANTS = [name for name in VARIANT_NAMES if VARIANTS[name]["evolution"]["batch_runs"]]

# Each variant's resolved config, embedded in its datasets' provenance: written
# with the main one when the run starts (the Snakefile's onstart), never while parsing.
for _name, _cfg in VARIANTS.items():
    PROVENANCE_FILES[f"{DATA}/variants/{_name}/config.json"] = json.dumps(_cfg, indent=2, sort_keys=True)


wildcard_constraints:
    variant="|".join(VARIANT_NAMES) if VARIANT_NAMES else "(?!)",


use rule evolve as variant_evolve with:
    output:
        f"{VDATA}/runs/run{{seed}}.nc",
    log:
        f"{VLOGS}/evolve/run{{seed}}.log",
    benchmark:
        f"{VBENCH}/evolve/run{{seed}}.tsv"
    params:
        **variant_params(
            settings=lambda wc: run_settings(variant_cfg(wc)["evolution"]),
            checkpoint=variant_checkpoint,
        ),
    resources:
        runtime=lambda wc: job_runtime_minutes("evolve", variant_cfg(wc)),
        mem_mb=2000,
    wildcard_constraints:
        variant="|".join(n for n in VARIANT_NAMES if n not in BATCHED_VARIANTS) or "(?!)",


# With evolution.batch_runs, a variant's runs are one job as well: one rule per
# such variant (its run count fixes the outputs); variant_evolve leaves them alone.
for _name in BATCHED_VARIANTS:
    _wc = [SimpleNamespace(variant=_name, seed=s) for s in range(1, VARIANTS[_name]["evolution"]["runs"] + 1)]

    rule:
        name:
            f"variant_evolve_runs_{_name}"
        output:
            [f"{DATA}/variants/{_name}/runs/run{wc.seed}.nc" for wc in _wc],
        log:
            f"{LOGS}/variants/{_name}/evolve/runs.log",
        benchmark:
            f"{BENCH}/variants/{_name}/evolve/runs.tsv"
        params:
            sbotlab=variant_params()["sbotlab"](_wc[0]),
            config_json=variant_params()["config_json"](_wc[0]),
            settings=run_settings(VARIANTS[_name]["evolution"]),
            seeds=" ".join(str(wc.seed) for wc in _wc),
            checkpoints=" ".join(variant_checkpoint(wc) for wc in _wc),
        threads: 1
        conda:
            conda_env
        resources:
            **evolve_runs_resources(VARIANTS[_name]),
        shell:
            EVOLVE_RUNS_SHELL


use rule evolution_combined as variant_evolution_combined with:
    input:
        variant_runs,
    output:
        f"{VDATA}/evolution.nc",
    log:
        f"{VLOGS}/evolution_combined.log",
    benchmark:
        f"{VBENCH}/evolution_combined.tsv"
    params:
        **variant_params(),


use rule select_chunk as variant_select_chunk with:
    input:
        evolution=f"{VDATA}/evolution.nc",
    output:
        f"{VDATA}/selection/chunk{{k}}.nc",
    log:
        f"{VLOGS}/selection/chunk{{k}}.log",
    benchmark:
        f"{VBENCH}/selection/chunk{{k}}.tsv"
    params:
        **variant_params(settings=lambda wc: settings(selection=variant_cfg(wc)["selection"])),
    resources:
        runtime=lambda wc: chunk_runtime_minutes(variant_cfg(wc)),
        mem_mb=2000,


use rule select_merge as variant_select_merge with:
    input:
        evolution=f"{VDATA}/evolution.nc",
        chunks=variant_chunks,
    output:
        f"{VDATA}/selection.nc",
    log:
        f"{VLOGS}/selection/merge.log",
    benchmark:
        f"{VBENCH}/selection/merge.tsv"
    params:
        **variant_params(),


use rule posteval as variant_posteval with:
    input:
        selection=f"{VDATA}/selection.nc",
    output:
        f"{VDATA}/posteval.nc",
    log:
        f"{VLOGS}/posteval.log",
    benchmark:
        f"{VBENCH}/posteval.tsv"
    params:
        **variant_params(settings=lambda wc: settings(posteval=variant_cfg(wc)["posteval"])),


use rule noise_sweep as variant_noise_sweep with:
    input:
        selection=f"{VDATA}/selection.nc",
    output:
        f"{VDATA}/noise_sweep.nc",
    log:
        f"{VLOGS}/noise_sweep.log",
    benchmark:
        f"{VBENCH}/noise_sweep.tsv"
    params:
        **noise_params(),


use rule noise_breakdown as variant_noise_breakdown with:
    input:
        selection=f"{VDATA}/selection.nc",
    output:
        f"{VDATA}/noise_breakdown.nc",
    log:
        f"{VLOGS}/noise_breakdown.log",
    benchmark:
        f"{VBENCH}/noise_breakdown.tsv"
    params:
        **noise_params(),


use rule traces as variant_traces with:
    input:
        selection=f"{VDATA}/selection.nc",
    output:
        f"{VDATA}/traces.nc",
    log:
        f"{VLOGS}/traces.log",
    benchmark:
        f"{VBENCH}/traces.tsv"
    params:
        **variant_params(settings=lambda wc: settings(phases=variant_cfg(wc)["phases"])),


use rule phases as variant_phases with:
    input:
        f"{VDATA}/traces.nc",
    output:
        f"{VDATA}/phases.nc",
    log:
        f"{VLOGS}/phases.log",
    benchmark:
        f"{VBENCH}/phases.tsv"
    params:
        **variant_params(),


use rule pool_roles as variant_pool_roles with:
    input:
        selection=f"{VDATA}/selection.nc",
        evolution=f"{VDATA}/evolution.nc",
    output:
        f"{VDATA}/pool_roles.nc",
    log:
        f"{VLOGS}/pool_roles.log",
    benchmark:
        f"{VBENCH}/pool_roles.tsv"
    params:
        **variant_params(
            settings=lambda wc: settings(pool_roles=variant_cfg(wc)["pool_roles"], posteval=variant_cfg(wc)["posteval"])
        ),


use rule run_findings as variant_run_findings with:
    input:
        evolution=f"{VDATA}/evolution.nc",
    output:
        f"{VDATA}/run_findings.nc",
    log:
        f"{VLOGS}/run_findings.log",
    benchmark:
        f"{VBENCH}/run_findings.tsv"
    params:
        **variant_params(
            settings=lambda wc: settings(run_findings=variant_cfg(wc)["run_findings"],
                                         posteval={k: variant_cfg(wc)["posteval"][k] for k in ("theta_n", "max_collisions")})
        ),


# The per-variant datasets the summary reads (the baseline's are the main ones).
VARIANT_DATASETS = ("evolution.nc", "posteval.nc", "noise_sweep.nc", "noise_breakdown.nc", "phases.nc", "pool_roles.nc",
                    "run_findings.nc")


rule variants_summary:
    input:
        baseline=[f"{DATA}/{name}" for name in VARIANT_DATASETS],
        variants=[f"{DATA}/variants/{v}/{name}" for v in VARIANT_NAMES for name in VARIANT_DATASETS],
    output:
        f"{DATA}/variants_summary.nc",
    log:
        f"{LOGS}/variants_summary.log",
    benchmark:
        f"{BENCH}/variants_summary.tsv"
    params:
        **COMMON,
        data=lambda wc, output: str(Path(output[0]).parent),
        names=" ".join(["baseline", *VARIANT_NAMES]),  # what the job reads from the config
    threads: 1
    conda:
        conda_env
    resources:
        runtime=10,
        mem_mb=3000,
    shell:
        "{params.sbotlab} variants-summary --data {params.data} --out {output} "
        "--workflow-config {params.config_json} > {log} 2>&1"


ALL_TARGETS.append(f"{DATA}/variants_summary.nc")
