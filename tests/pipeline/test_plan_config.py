"""PlanConfig and EvalConfig validate themselves (errors name config fields); commands name their flags."""

import pytest

from fmlog.cli import flag_of
from fmlog.errors import ConfigError
from fmlog.cli import eval as eval_command, plan as plan_command
from fmlog.batch.eval import EvalConfig
from fmlog.plan.plan import PlanConfig
from fmlog.render import RenderConfig


@pytest.mark.parametrize("kwargs, field", [
    ({"num_seeds": 0}, "PlanConfig.num_seeds"), ({"num_seeds": 2.0}, "PlanConfig.num_seeds"),
    ({"iterations": -1}, "PlanConfig.iterations"), ({"record_stride": 0}, "PlanConfig.record_stride"),
    ({"run_seed": -3}, "PlanConfig.run_seed"), ({"init": "fm-0"}, "PlanConfig.init"),
    ({"camera": 1, "render": RenderConfig(num_cameras=1)}, "PlanConfig.camera"),
])
def test_plan_config_names_the_field(kwargs, field):
    with pytest.raises(ConfigError) as info:
        PlanConfig(**kwargs)
    assert info.value.field == field and str(info.value).startswith(field) and "--" not in str(info.value)


@pytest.mark.parametrize("kwargs, field", [
    ({"splits": ("seen", "later")}, "EvalConfig.splits"), ({"budgets": (-1, 5)}, "EvalConfig.budgets"),
    ({"inits": ()}, "EvalConfig.inits"), ({"inits": ("linear", "fast")}, "EvalConfig.inits"),
    ({"num_seeds": 0}, "EvalConfig.num_seeds"),
])
def test_eval_config_names_the_field(kwargs, field):
    with pytest.raises(ConfigError) as info:
        EvalConfig(**kwargs)
    assert info.value.field == field and "--" not in str(info.value)


def test_commands_map_fields_to_their_flags():
    with pytest.raises(ConfigError) as info:
        PlanConfig(num_seeds=0)
    assert flag_of(plan_command, info.value) == "--num-seeds: "
    with pytest.raises(ConfigError) as info:
        EvalConfig(budgets=(-1,))
    assert flag_of(eval_command, info.value) == "--budgets: "
    assert flag_of(plan_command, ConfigError("no field")) == ""


def test_plan_command_names_flag_and_field(tmp_path):
    from pipeline_cli import fmlog

    proc = fmlog("plan", "fmlog/scene/builtin/demo_problem.json", "--num-seeds", "0",
                 "--out", tmp_path / "r", check=False)
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("fmlog")]  # pybullet prints a banner
    assert proc.returncode == 2 and len(lines) == 1
    assert lines[0] == "fmlog plan: error: --num-seeds: PlanConfig.num_seeds = 0: must be an integer >= 1"
    assert not (tmp_path / "r").exists()
