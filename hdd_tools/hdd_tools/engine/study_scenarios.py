"""The study's scenarios: the paper's four (engine.run_config.SCENARIOS) and the ones beyond it (no rclpy here).

A scenario beyond the paper is a params file `hdd_tools/config/<name>.yaml` layered on the defaults (the 'step'
scenario file, which sets nothing but a 1 um step); its runs carry the scenario name in their run information.
"""
from __future__ import annotations

from pathlib import Path

from hdd_tools.engine.run_config import SCENARIOS, ConfigError, RunConfig, build_run_config, config_dir

PAPER_SCENARIOS: tuple[str, ...] = SCENARIOS
# name -> why it is in the study
EXTRA_SCENARIOS: dict[str, str] = {
    "fast_track": "20 um, 40 Hz sine at u_max = 20 V: the head slides (peak |qd'| = 5 vs), so the NN has friction "
                  "to learn",
}
STUDY_SCENARIOS: tuple[str, ...] = (*PAPER_SCENARIOS, *EXTRA_SCENARIOS)


def extra_scenario_file(name: str) -> Path:
    """The params file of a scenario beyond the paper: installed share dir, else the source tree."""
    for folder in (config_dir(), Path(__file__).resolve().parents[2] / "config"):
        if (folder / f"{name}.yaml").is_file():
            return folder / f"{name}.yaml"
    raise ConfigError(f"scenario {name!r}: no file {name}.yaml in {config_dir()}")


def study_config(scenario: str, controller: str, overrides: list[str] | None = None) -> RunConfig:
    """The RunConfig of one study run (scenario file, controller type, overrides)."""
    if scenario in PAPER_SCENARIOS:
        return build_run_config(scenario, controller, overrides=overrides)
    if scenario not in EXTRA_SCENARIOS:
        raise ConfigError(f"unknown scenario {scenario!r}, must be one of {', '.join(STUDY_SCENARIOS)}")
    cfg = build_run_config("step", controller, [str(extra_scenario_file(scenario))], overrides)
    cfg.scenario = scenario
    return cfg
