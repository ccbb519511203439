"""Typed stage settings (sbotlab/settings/sections.py): read from the resolved config, checked, and the command-line options
generated from their fields."""
import argparse
import json
from dataclasses import dataclass

import pytest

from sbotlab import cli
from sbotlab.settings import config, sections
from sbotlab.settings.config import ConfigError, knob

SECTIONS = (sections.EvolutionConfig, sections.SelectionConfig, sections.PostevalConfig, sections.SnapshotsConfig,
            sections.RaceSampleConfig, sections.PoolRolesConfig, sections.RunFindingsConfig, sections.RoleMapConfig,
            sections.NoiseConfig, sections.PhasesConfig, sections.RobotTestsConfig, sections.ScalabilityConfig,
            sections.SwarmEvolutionConfig)


def _scale(name):
    return config.resolve({"scale": name}, scales_dir=config.ROOT / "config" / "scales")


@pytest.mark.parametrize("scale", config.SCALES)
def test_every_section_of_every_scale_reads_back_as_it_was(scale):
    cfg = _scale(scale)
    for stage in SECTIONS:
        assert stage.from_config(cfg).section() == cfg[stage.SECTION], stage.SECTION
    known = {s.SECTION for s in SECTIONS} | {"scale", "variants"}
    assert set(cfg) == known, "a config section without its stage dataclass"


def test_evolution_embeds_the_ga_settings():
    evo = sections.EvolutionConfig.from_config(_scale("test"))
    assert evo.ga.population == evo.ga.n_parents * evo.ga.copies == 100
    assert "population" in sections.EvolutionConfig.keys() and "gene_range" not in sections.EvolutionConfig.keys()
    assert evo.replace(mutation_sigma=2.0).ga.mutation_sigma == 2.0 and evo.ga.mutation_sigma == 0.5


@pytest.mark.parametrize("change, message", [
    ({"trails": 3}, "noise.trails is not a key of this section"),
    ({"seed": None}, "noise.seed is missing"),
    ({"trials": 0}, "noise.trials = 0: must be an integer >= 1"),
    ({"levels": [0.0, 0.1, 0.1]}, "noise.levels repeats 0.1"),
    ({"trials": 1}, "phases.trials = 1: must be an integer >= 2"),
])
def test_a_bad_section_fails_naming_the_key(change, message):
    stage = sections.PhasesConfig if message.startswith("phases") else sections.NoiseConfig
    section = {**_scale("test")[stage.SECTION], **change}
    section = {k: v for k, v in section.items() if v is not None}
    with pytest.raises(ConfigError, match=message):
        stage.from_section(section)


def test_values_take_the_annotated_type():
    noise = sections.NoiseConfig.from_section({"levels": [0, 1], "trials": 2, "seed": 3})
    assert noise.levels == (0.0, 1.0) and all(type(v) is float for v in noise.levels)
    assert noise.section()["levels"] == [0.0, 1.0]


def _parser(*uses):
    parser = argparse.ArgumentParser()
    sections.add_options(parser, *uses)
    return parser


def test_a_field_added_to_a_stage_dataclass_is_a_command_line_option():
    """book/extending.md's worked example: one field, one option (name, type and help from the field)."""

    @dataclass(frozen=True)
    class Extended(sections.NoiseConfig):
        bootstrap_resamples: int = knob("bootstrap resamples of each confidence interval")

    parser = _parser(Extended)
    (option,) = [a for a in parser._actions if "--bootstrap-resamples" in a.option_strings]
    assert option.type is int and option.dest == "bootstrap_resamples" and option.default is None
    assert option.help.startswith("bootstrap resamples of each confidence interval (noise.bootstrap_resamples)")
    assert "bootstrap_resamples" in Extended.keys()


def test_options_follow_the_annotations():
    args = _parser(sections.EvolutionConfig).parse_args(["--no-batch-runs", "--mutation-rate", "0.5"])
    assert (args.batch_runs, args.mutation_rate, args.generations) == (False, 0.5, None)
    parser = _parser(sections.SelectionConfig)
    assert parser.parse_args(["--method", "exhaustive"]).method == "exhaustive"
    with pytest.raises(SystemExit):
        parser.parse_args(["--method", "guess"])
    assert _parser(sections.NoiseConfig).parse_args(["--levels", "0", "0.5"]).levels == [0.0, 0.5]
    args = _parser(sections.RobotTestsConfig).parse_args(["--sweep", '{"profile": "red", "strengths": [0, 1]}'])
    assert args.sweep == {"profile": "red", "strengths": [0, 1]}


def test_an_option_names_only_the_keys_a_command_uses():
    parser = _parser(sections.SnapshotsConfig, sections.uses(sections.PostevalConfig, "max_collisions"))
    args = parser.parse_args(["--max-collisions", "3", "--seed", "9"])
    (snap, post), cfg = sections.from_args(args, sections.SnapshotsConfig, sections.uses(sections.PostevalConfig, "max_collisions"))
    assert (snap.seed, post.max_collisions, post.seed) == (9, 3, _scale("quick")["posteval"]["seed"])
    assert cfg["snapshots"]["seed"] == 9 and cfg["posteval"]["max_collisions"] == 3
    with pytest.raises(TypeError, match="no key theta"):
        sections.uses(sections.PostevalConfig, "theta")


def test_the_workflow_config_file_supplies_the_settings_and_is_embedded_unchanged(tmp_path):
    cfg = {**_scale("test"), "noise": {"levels": [0.0, 1.0], "trials": 5, "seed": 7}}
    path = tmp_path / "config.json"
    path.write_text(json.dumps(cfg))
    args = _parser(sections.NoiseConfig).parse_args(["--workflow-config", str(path)])
    (noise,), got = sections.from_args(args, sections.NoiseConfig)
    assert (noise.trials, noise.seed) == (5, 7) and got == cfg


def test_an_override_is_checked_by_the_schema_and_the_cross_checks():
    args = _parser(sections.NoiseConfig).parse_args(["--trials", "0", "--scale", "test"])
    with pytest.raises(cli.UsageError, match="noise.trials = 0: must be an integer >= 1"):
        sections.from_args(args, sections.NoiseConfig)
    args = _parser(sections.EvolutionConfig).parse_args(["--population", "99", "--scale", "test"])
    with pytest.raises(cli.UsageError, match="evolution.population must equal evolution.n_parents x evolution.copies"):
        sections.from_args(args, sections.EvolutionConfig)
    # a section the command does not read need not fit: few generations by hand, whatever the selection's
    args = _parser(sections.EvolutionConfig).parse_args(["--generations", "2", "--scale", "quick"])
    assert sections.from_args(args, sections.EvolutionConfig)[0][0].generations == 2


def test_a_workflow_config_without_the_section_is_a_usage_error(tmp_path):
    path = tmp_path / "config.json"
    path.write_text(json.dumps({"scale": "test"}))
    args = _parser(sections.PhasesConfig).parse_args(["--workflow-config", str(path)])
    with pytest.raises(cli.UsageError, match="the config has no 'phases' section"):
        sections.from_args(args, sections.PhasesConfig)


def test_a_stage_field_without_help_is_refused():
    @dataclass(frozen=True)
    class Careless(sections.PhasesConfig):
        extra: int = 0

    with pytest.raises(TypeError, match="Careless.extra is not declared with sbotlab.settings.config.knob"):
        Careless.keys()


@pytest.mark.parametrize("command, stage", [
    ("evolve", sections.EvolutionConfig), ("select-chunk", sections.SelectionConfig), ("posteval", sections.PostevalConfig),
    ("snapshots", sections.SnapshotsConfig), ("noise-sweep", sections.NoiseConfig), ("noise-breakdown", sections.NoiseConfig),
    ("traces", sections.PhasesConfig), ("robot-tests", sections.RobotTestsConfig), ("pool-roles", sections.PoolRolesConfig),
    ("scalability", sections.ScalabilityConfig),
])
def test_every_stage_command_reads_the_workflow_config_and_offers_its_settings(command, stage):
    parser = argparse.ArgumentParser()
    cli.resolve(cli.COMMANDS[command][0])(parser)
    options = {s for a in parser._actions for s in a.option_strings}
    assert {"--workflow-config", "--scale"} <= options
    keys = stage.run_keys() if stage is sections.EvolutionConfig else stage.keys()
    assert {"--" + k.replace("_", "-") for k in keys} <= options


def test_read_yaml_reads_every_yaml_text_of_the_project_as_safe_load_does():
    """``io.read_yaml`` takes PyYAML's C parser where it is built in: the same values, types included, for every
    config, schema, profile and table of contents, and every chapter's front matter."""
    import yaml

    from sbotlab.book.dag import front_matter_text
    from sbotlab.data.io import read_yaml

    root = config.ROOT
    texts = {str(p): p.read_text() for pattern in ("config/**/*.yaml", "workflow/**/*.yaml", "profiles/**/*.yaml",
                                                    "book/*.yml") for p in root.glob(pattern)}
    texts.update((str(page), front_matter_text(page)) for page in root.glob("book/*.md"))
    texts = {name: text for name, text in texts.items() if text is not None}
    assert len(texts) > 20 and any("schema" in name for name in texts), sorted(texts)
    as_json = lambda v: json.dumps(v, sort_keys=True, default=repr)  # noqa: E731  (types show: 1 vs 1.0 vs "1")
    for name, text in texts.items():
        assert as_json(read_yaml(text)) == as_json(yaml.safe_load(text)), name
