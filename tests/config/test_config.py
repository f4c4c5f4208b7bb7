import time

import pytest

from qexplore.config import TrainConfig, dump_config, load_config, preset_names


def test_paper_preset_is_table_ii():
    config, name = load_config("paper")
    assert name == "paper" and config == TrainConfig()
    assert (config.buffer.batch_size, config.buffer.size, config.loss.gamma) == (32, 5000, 0.85)
    assert config.loss.loss_function == "euclidean"  # Caffe's, as the paper trained with
    assert (config.optim.optimizer, config.optim.lr, config.optim.momentum) == ("sgd", 1e-6, 0.9)
    assert (config.collector.iterations, config.optim.lr_step, config.optim.lr_gamma) == (
        15000,
        10000,
        0.1,
    )
    assert "paper" in preset_names()


def test_dotted_overrides_and_round_trip(tmp_path):
    config, _ = load_config(
        "paper",
        [
            "optim.lr=1e-4",
            "env.world=circular",
            "model.hidden=[64, 32, 16]",
            "optim.optimizer=adam",
        ],
    )
    assert config.optim.lr == 1e-4 and config.env.world == "circular"
    assert config.model.hidden == (64, 32, 16)
    path = dump_config(config, tmp_path / "config.yaml")
    again, _ = load_config(path)
    assert again == config


BAD = [
    (["optim.lrate=1"], r"Unknown config key\(s\) \['optim.lrate'\].*valid keys: .*'optim.lr'"),
    (["trainer.lr=1"], r"Unknown config key\(s\) \['trainer'\].*valid keys"),
    (["optim.lr=-1e-3"], r"optim.lr=-0.001: must be > 0"),
    (["buffer.batch_size=6000"], r"buffer.batch_size=6000: must be between 1 and buffer.size"),
    (["optim.optimizer=rmsprop"], r"optim.optimizer='rmsprop': one of \['sgd', 'adam'\]"),
    (["env.world=moon"], r"env.world='moon'.*Unknown world 'moon'.*straight"),
    (["eval.max_steps=0"], r"eval.max_steps=0: must be >= 1"),
    (["collector.iterations=ten"], r"collector.iterations needs a number"),
    (["collector.iterations=1.5"], r"collector.iterations needs a whole number"),
    (["env.noise=maybe"], r"env.noise needs true or false"),
    (
        ["env.noise_probability=0"],
        r"env.noise_probability=0.0: must be in \(0, 1\]; env.noise=false",
    ),
    (["loss.double_dqn=true"], r"loss.double_dqn=True: needs loss.target_update"),
    (["exploration.eps_end=0.9", "exploration.eps_init=0.5"], r"must not exceed"),
    (["optim.lr"], r"must look like section.key=value"),
    (["device=gpu"], r"device='gpu': 'cpu', 'cuda' or 'cuda:N'"),
    (
        ["env.renderer=opengl"],
        r"env.renderer='opengl': must be one of \('tiny', 'egl', 'auto'\)\.$",
    ),
    (["collector.backend=mpi"], r"collector.backend='mpi': one of \['local', 'ray'\]"),
    (["collector.num_envs=0"], r"collector.num_envs=0: must be >= 1"),
    (["collector.backend=ray", "collector.num_envs=2"], r"num_envs=2: must be 1 with .*ray"),
    (["ray.address=somewhere"], r"ray.address='somewhere'"),
    (["logger.wandb_mode=cloud"], r"logger.wandb_mode='cloud': one of \['offline', 'online'\]"),
    (["model=transformer"], r"model.kind='transformer': one of \['two_stage', 'end_to_end', "),
    (["model.frame_stack=0"], r"model.frame_stack=0: must be >= 1"),
    (
        ["model=fine_tune", "model.frame_stack=2"],
        r"model.frame_stack=2: must be 1 with .*fine_tune",
    ),
    (["loss.n_steps=0"], r"loss.n_steps=0: must be >= 1"),
    (["buffer.beta=2"], r"buffer.beta=2.0: must be in \[0, 1\]"),
    (["env.reward=speed"], r"env.reward='speed': must be one of \('paper', 'progress'\)"),
    (["env.turn_penalty=-0.1"], r"env.turn_penalty=-0.1: must be >= 0"),
    (["env.flip_penalty=-0.5"], r"env.flip_penalty=-0.5: must be >= 0"),
    (["eval.start_jitter_along=-0.1"], r"eval.start_jitter_along=-0.1: must be >= 0"),
    (["eval.start_jitter_yaw=-1"], r"^Invalid .* eval.start_jitter_yaw=-1.0: must be >= 0\.$"),
    (["env.width=0"], r"^Invalid config value env.width=0: must be a positive integer\.$"),
    (["env.max_episode_steps=0"], r"env.max_episode_steps=0: must be a positive integer"),
    (["env.start_jitter_yaw=-1"], r"env.start_jitter_yaw=-1.0: must be >= 0"),
    (["env.procedural_widths=[3.0, 3.5]"], r"procedural settings.*width_range"),
    (["env.world=procedural", "env.new_world_every=0"], r"new_world_every"),
    (
        ["env.noise=true", "eval.noisy_too=true"],
        r"eval.noisy_too=True: adds noisy test "
        r"episodes to a run trained on clean depth",
    ),
    (["seed=-1"], r"seed=-1: must be in \[0, 2\*\*32 - 1\]"),
    (["seed=4294967296"], r"seed=4294967296: must be in"),
    (["optim.lr=inf"], r"optim.lr needs a finite number, got 'inf'"),  # trained on to nan
    (["buffer.size=.inf"], r"buffer.size needs a finite number, got inf"),
    (["collector.iterations=nan"], r"collector.iterations needs a finite number"),
    (["env.start_jitter_xy=inf"], r"env.start_jitter_xy needs a finite number"),
    (["optim.lr=[1"], r"Override 'optim.lr=\[1': the value is not valid YAML"),
    (
        ["optim=1"],
        r"Config section optim must be a mapping of its keys \(override one with "
        r"optim.KEY=VALUE\), got 1",
    ),
    (["env.world="], r"env.world needs a str, got None \(an empty or null value\)"),
    (["env.world=procedural:heldout"], r"env.world='procedural:heldout': the held-out"),
    (["env.world=procedural:validation"], r"'procedural:validation'. networks, seeds from"),
    (["env.world=procedural:1000019"], r"env.world='procedural:1000019': the held-out"),
    (["env.world=procedural:2000003"], r"env.world='procedural:2000003': the held-out"),
]


@pytest.mark.parametrize("overrides, message", BAD, ids=[b[1][:30] for b in BAD])
def test_invalid_configs_fail_fast_with_the_key(overrides, message):
    start = time.perf_counter()
    with pytest.raises(ValueError, match=message):
        load_config("paper", overrides)
    assert time.perf_counter() - start < 1.0


def test_unknown_preset_lists_the_valid_ones(tmp_path):
    with pytest.raises(ValueError, match=r"Unknown preset 'fast'; use one of \['paper'"):
        load_config("fast")
    broken = tmp_path / "broken.yaml"
    broken.write_text("optim: [unclosed\n")
    with pytest.raises(ValueError, match="not valid YAML"):
        load_config(broken)
    listed = tmp_path / "listed.yaml"
    listed.write_text("- optim\n- env\n")
    with pytest.raises(ValueError, match="'listed' must be a YAML mapping of sections .* list"):
        load_config(listed, ["optim.lr=1"])
    with pytest.raises(ValueError, match="does not exist"):
        load_config(tmp_path / "missing.yaml")
    latin = tmp_path / "latin.yaml"
    latin.write_bytes(b"env:\n  world: caf\xe9\n")
    with pytest.raises(ValueError, match=r"'latin' \(.*latin.yaml\) is not valid YAML"):
        load_config(latin)


def test_model_shorthand_keeps_the_other_model_keys():
    config, _ = load_config("tuned", ["model=end_to_end", "model.dueling=true"])
    assert config.model.kind == "end_to_end" and config.model.dueling
    assert config.model.hidden == (256, 128, 64) and config.model.observation_key == "depth"


def test_the_test_env_is_seeded_past_every_training_env():
    # Training env i is seeded seed + i: a test env at seed + 1 drew the same start jitter and
    # noise as training env 1 whenever there were two.
    assert load_config("paper", ["seed=5"])[0].test_seed == 6  # one env: seed + 1, as always
    for backend_keys, streams in (
        (["collector.num_envs=3"], 3),
        (["collector.backend=ray", "collector.num_workers=2"], 2),
    ):
        config = load_config("paper", ["seed=5", *backend_keys])[0]
        assert config.collector.envs_per_iteration == streams and config.test_seed == 5 + streams


@pytest.mark.parametrize("name", ["a/../..", "..", ".", "/tmp/x", "a\\b", "runs/x"])
def test_a_run_name_is_one_folder_name(name):
    # logger.name=a/../.. once slipped past the "folder exists" check and wrote a run into a
    # non-empty folder two levels up.
    with pytest.raises(
        ValueError,
        match=r"is not a folder name: a run name is one path "
        r"component",
    ):
        load_config("tuned", [f"logger.name={name}"])
    assert load_config("tuned", ["logger.name=my_run"])[0].logger.name == "my_run"


def test_env_settings_reach_the_simulator_by_their_names_there():
    """Every env field is the simulator's (by its name in CorridorConfig) or the perception
    pipeline's; a new field must be one or the other."""
    import dataclasses

    from qexplore.config.env import EnvSection, corridor_settings
    from qexplore.envs import CorridorConfig

    pipeline = {
        "world",
        "downsample_mode",
        "noise",
        "noise_probability",
        "cnn_weights",
        "new_world_every",
        "procedural_widths",
        "procedural_nodes",
        "procedural_extra_edges",
    }
    simulator = {f.name for f in dataclasses.fields(CorridorConfig)}
    for field in dataclasses.fields(EnvSection):
        assert (field.name in simulator) != (field.name in pipeline), field.name
    section = EnvSection(
        width=80,
        height=60,
        max_episode_steps=77,
        start_jitter_xy=0.2,
        start_jitter_yaw=0.1,
        start_jitter_along=0.0,
        reward="progress",
        turn_penalty=0.5,
        flip_penalty=0.25,
        clearance_penalty=2.0,
        clearance_margin=0.3,
    )
    given = section.simulator
    assert (given.width, given.height) == (80, 60)
    assert given.camera_height == CorridorConfig().camera_height  # metres, not pixels
    for field in (
        "max_episode_steps",
        "start_jitter_xy",
        "start_jitter_yaw",
        "start_jitter_along",
        "reward",
        "turn_penalty",
        "flip_penalty",
        "clearance_penalty",
        "clearance_margin",
        "renderer",
    ):
        assert getattr(given, field) == getattr(section, field), field
    assert corridor_settings(section) == {
        f.name: getattr(section, f.name)
        for f in dataclasses.fields(EnvSection)
        if f.name not in pipeline
    }


def test_a_simulator_refusal_keeps_its_message_and_parts_across_processes():
    import pickle

    from qexplore.envs import CorridorConfig
    from qexplore.envs.config import SettingError

    with pytest.raises(SettingError) as refused:
        CorridorConfig(min_range=5.0)
    assert str(refused.value) == "min_range (5.0) must be lower than max_range (4.0)."
    again = pickle.loads(pickle.dumps(refused.value))
    assert (again.name, again.value, again.allowed, str(again)) == (
        "min_range",
        5.0,
        "must be lower than max_range (4.0)",
        str(refused.value),
    )


def test_procedural_settings_are_checked_without_generating_a_network(monkeypatch):
    import qexplore.envs.procedural as procedural
    from qexplore.config.env import EnvSection

    def refuse(*args, **kwargs):
        raise AssertionError("a network was generated to check the settings")

    monkeypatch.setattr(procedural, "procedural_grid", refuse)
    section = EnvSection(world="procedural", procedural_widths=(1.6, 1.9), procedural_nodes=(4, 3))
    assert section.world_source().width_range == (1.6, 1.9)
    with pytest.raises(ValueError, match="env.procedural_.*width_range"):
        EnvSection(world="procedural", procedural_widths=(1.0, 3.5))


def test_a_map_world_is_read_once_on_its_way_to_the_simulators(monkeypatch, tmp_path):
    """The config reads the map; the training and test envs are given what it read."""
    import qexplore.envs.worlds as worlds
    from qexplore.evaluation import make_eval_envs
    from qexplore.pipeline import make_training_env

    config, _ = load_config(
        "tuned", ["env.world=tests/data/square_loop.map", "eval.noisy_too=true"]
    )
    reads = []
    monkeypatch.setattr(worlds, "load_map", lambda *a, **k: reads.append(a))
    envs = [
        make_training_env(config.env, config.seed, model=config.model),
        *make_eval_envs(config).values(),
    ]
    try:
        assert reads == []
        assert [env.base_env.sim.world.name for env in envs] == ["square_loop"] * 3
    finally:
        for env in envs:
            env.close()
