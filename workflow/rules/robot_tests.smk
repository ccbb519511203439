# Stage 'robot_tests': Table 1 in simulation (section 6.1).  The real-robot
# test protocol (no time or collision limit, failure after 60 s out of camera
# range, grip attempts classed I1 / I2) on the selected controller, under the
# conditions and perception profiles of config robot_tests.
ROBOT_TESTS = config["robot_tests"]


rule robot_tests:
    input:
        selection=f"{DATA}/selection.nc",
    output:
        f"{DATA}/robot_tests.nc",
    log:
        f"{LOGS}/robot_tests.log",
    benchmark:
        f"{BENCH}/robot_tests.tsv"
    params:
        **COMMON,
        settings=settings(robot_tests=ROBOT_TESTS),
    threads: 1
    conda:
        conda_env
    resources:
        runtime=job_runtime_minutes("robot_tests", config),
        mem_mb=3000,
    shell:
        "{params.sbotlab} robot-tests --selection {input.selection} --out {output} "
        "--workflow-config {params.config_json} > {log} 2>&1"


ALL_TARGETS.append(f"{DATA}/robot_tests.nc")
