# Stage 'scalability': beyond two robots (section 7's open question).  The
# selected controller cloned onto each of config scalability.n_robots robots,
# started on a ring (neighbours scalability.spacing cm apart, orientations from
# Theta_8), under the robot-test protocol's time cap (robot_tests.time_cap) and
# no collision limit; a trial also ends once all robots form one structure.
SCALABILITY = config["scalability"]


rule scalability:
    input:
        selection=f"{DATA}/selection.nc",
    output:
        f"{DATA}/scalability.nc",
    log:
        f"{LOGS}/scalability.log",
    benchmark:
        f"{BENCH}/scalability.tsv"
    params:
        **COMMON,
        settings=settings(scalability=SCALABILITY, robot_tests={"time_cap": config["robot_tests"]["time_cap"]}),
    threads: 1
    conda:
        conda_env
    resources:
        runtime=job_runtime_minutes("scalability", config),
        mem_mb=3000,
    shell:
        "{params.sbotlab} scalability --selection {input.selection} --out {output} "
        "--workflow-config {params.config_json} > {log} 2>&1"


ALL_TARGETS.append(f"{DATA}/scalability.nc")
