"""Renamed config keys (RENAMED_KEYS) still load under their old names, with a FutureWarning."""

import re
import warnings

import pytest
import yaml

from qexplore.config import config_changes, config_values, dump_config, load_config, load_run_config
from qexplore.config.loading import RENAMED_KEYS
from qexplore.config.run import TrainConfig


def load_warned(preset, overrides=()):
    """The config, and the FutureWarnings that loading it gave."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        config, _ = load_config(preset, overrides)
    return config, [str(w.message) for w in caught if w.category is FutureWarning]


def preset_file(tmp_path, env, name="old.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump({"env": env}))
    return path


def test_every_new_name_is_a_config_key_and_no_old_one_is():
    keys = config_values(TrainConfig())
    assert set(RENAMED_KEYS.values()) <= keys.keys()
    assert not set(RENAMED_KEYS) & keys.keys()


def test_an_old_override_loads_as_the_new_key_with_one_warning():
    config, warned = load_warned("paper", ["env.camera_width=80"])
    assert config.env.width == 80 and config.env.height == 120
    assert warned == [
        "Config key env.camera_width is now called env.width: rename it in the "
        "overrides. The old name still loads, but a later qexplore will refuse it."
    ]


def test_an_old_preset_loads_as_the_new_one(tmp_path):
    path = preset_file(tmp_path, {"world": "circular", "camera_width": 80, "camera_height": 60})
    config, warned = load_warned(path)
    assert (config.env.width, config.env.height) == (80, 60)
    assert (
        config == load_config("paper", ["env.world=circular", "env.width=80", "env.height=60"])[0]
    )
    assert len(warned) == 2
    assert warned[0].startswith(
        f"Config key env.camera_width is now called env.width: rename it in preset 'old' ({path})."
    )
    assert "env.camera_height is now called env.height" in warned[1]


def test_an_old_run_config_loads_and_is_saved_with_the_new_names(tmp_path):
    preset_file(tmp_path, {"camera_height": 60}, name="config.yaml")
    with pytest.warns(
        FutureWarning,
        match=r"env.camera_height is now called env.height: "
        r"rename it in the run config .*config.yaml",
    ):
        config = load_run_config(tmp_path)
    assert config.env.height == 60
    saved = yaml.safe_load(dump_config(config, tmp_path / "again.yaml").read_text())["env"]
    assert saved["height"] == 60 and "camera_height" not in saved


def test_an_old_key_set_twice_warns_once(tmp_path):
    path = preset_file(tmp_path, {"camera_width": 80})
    config, warned = load_warned(path, ["env.camera_width=40"])
    assert config.env.width == 40
    assert len(warned) == 1 and f"rename it in preset 'old' ({path}) and the overrides" in warned[0]


def test_a_new_override_replaces_an_old_preset_key(tmp_path):
    config, warned = load_warned(preset_file(tmp_path, {"camera_width": 80}), ["env.width=40"])
    assert config.env.width == 40 and len(warned) == 1


def test_an_old_key_in_a_whole_section_override():
    config, warned = load_warned("paper", ["env={world: circular, camera_width: 80}"])
    assert (config.env.world, config.env.width) == ("circular", 80) and len(warned) == 1


def test_the_old_and_the_new_name_together_are_refused(tmp_path):
    both = (
        "Both env.camera_width and env.width are set in {}: they are the old and the new "
        "name of one key; keep only env.width."
    )
    overrides = re.escape(both.format("the overrides"))
    with pytest.raises(ValueError, match=f"^{overrides}$"):
        load_config("paper", ["env.camera_width=80", "env.width=80"])
    with pytest.raises(ValueError, match=f"^{overrides}$"):
        load_config("paper", ["env.width=80", "env.camera_width=80"])
    with pytest.raises(ValueError, match=f"^{overrides}$"):
        load_config("paper", ["env={width: 80, camera_width: 80}"])
    path = preset_file(tmp_path, {"camera_width": 80, "width": 80})
    in_preset = re.escape(both.format(f"preset 'old' ({path})"))
    with pytest.raises(ValueError, match=f"^{in_preset}$"):
        load_config(path)


def test_the_eval_rounds_keys_load_under_their_test_names():
    config, warned = load_warned(
        "paper", ["eval.test_interval=7", "eval.test_episodes=2", "eval.test_max_steps=30"]
    )
    assert (config.eval.interval, config.eval.episodes, config.eval.max_steps) == (7, 2, 30)
    assert [w.split(":")[0] for w in warned] == [
        "Config key eval.test_interval is now called eval.interval",
        "Config key eval.test_episodes is now called eval.episodes",
        "Config key eval.test_max_steps is now called eval.max_steps",
    ]


def test_a_resume_point_saved_under_the_old_names_has_no_changes_against_the_new_ones():
    # A resume point keeps the config's dotted values as they were named when it was saved.
    values = config_values(load_config("paper")[0])
    saved = {old: values[new] for old, new in RENAMED_KEYS.items()} | {
        key: value for key, value in values.items() if key not in RENAMED_KEYS.values()
    }
    assert set(RENAMED_KEYS) <= saved.keys()
    assert config_changes(saved, values) == []
    assert config_changes({**saved, "eval.test_interval": 7}, values) == [
        "eval.interval: 7 -> 1000"
    ]
