import os
import subprocess
import sys

import pytest

from qexplore.cli import main
from tests.helpers.cli import main_in_a_fresh_process


def test_worlds_lists_builtins(capsys):
    assert main(["worlds"]) == 0
    out = capsys.readouterr().out
    for name in ("straight", "circular", "pretrain", "procedural:<seed>"):
        assert name in out


def test_worlds_draw_writes_pngs(tmp_path, capsys, map_path):
    assert (
        main(
            [
                "worlds",
                "--draw",
                "straight",
                "procedural:2",
                str(map_path),
                "--out",
                str(tmp_path),
                "--pixels",
                "120",
            ]
        )
        == 0
    )
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["procedural_2.png", "square_loop.png", "straight.png"]
    assert "start (0.60, 0.00, 0 deg)" in capsys.readouterr().out


def test_unknown_world_is_a_clear_error(capsys):
    assert main(["worlds", "--draw", "nowhere"]) == 2
    assert "Unknown world 'nowhere'" in capsys.readouterr().err
    assert main(["worlds", "--draw", "procedural"]) == 2  # a distribution, not one world
    assert "'procedural' is a set of worlds" in capsys.readouterr().err


def test_an_output_path_that_cannot_be_made_is_an_error_not_a_traceback(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["worlds", "--draw", "straight", "--out", str(blocker / "sub")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("qexplore worlds: error: ") and str(blocker) in err
    assert "Traceback" not in err
    assert f"{blocker} is a file, where a folder is needed" in err


@pytest.mark.parametrize(
    "command, out, message",
    [
        (["play", "no_such_run"], "file/sub/clip.gif", "file is a file, where a folder is needed"),
        (["play", "no_such_run"], "clip.gif", "clip.gif is a folder; give the name of the file"),
        (["compare", "--runs", "nowhere"], "file/sub", "file is a file, where a folder is needed"),
    ],
)
def test_an_output_that_cannot_be_written_is_refused_before_any_work(
    tmp_path, capsys, command, out, message
):
    (tmp_path / "file").write_text("")
    (tmp_path / "clip.gif").mkdir()
    assert main([*command, "--out", str(tmp_path / out)]) == 2
    err = capsys.readouterr().err
    assert message in err and "partial" not in err  # before the run or the runs are read


def test_pretrain_checks_its_arguments_before_collecting(tmp_path, capsys, monkeypatch):
    from qexplore.trainers import dataset, pretrain

    for module in (dataset, pretrain):
        monkeypatch.setattr(module, "collect", lambda *a, **k: pytest.fail("collected first"))
    out = str(tmp_path / "cnn.pt")
    assert main(["pretrain", "--out", out, "--eval-worlds", "nowhere"]) == 2
    assert "Unknown world 'nowhere'" in capsys.readouterr().err
    assert main(["pretrain", "--out", out, "--frames", "1"]) == 2  # fewer frames than worlds
    assert "frames must be >=" in capsys.readouterr().err
    assert main(["pretrain", "--out", str(tmp_path / "cnn.json")]) == 2  # its report's name
    assert "names the report: give the weights file" in capsys.readouterr().err
    (tmp_path / "cnn.json").write_text("{}")  # a report kept from an earlier training
    assert main(["pretrain", "--out", out]) == 2
    assert "cnn.json exists already; pass --overwrite" in capsys.readouterr().err
    assert (tmp_path / "cnn.json").read_text() == "{}"
    assert (
        main(["collect", "--worlds", "straight", "nowhere", "--out", str(tmp_path / "data.pt")])
        == 2
    )
    assert "worlds[1]: Unknown world 'nowhere'" in capsys.readouterr().err
    from qexplore.config.pretraining import CollectConfig

    assert CollectConfig(worlds=("pretrain", "procedural")).worlds[1] == "procedural"  # README's


def test_help_shows_the_defaults(capsys):
    for command, default in (("train", "(default: paper)"), ("pretrain", "(default: 6000)")):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        assert default in " ".join(capsys.readouterr().out.split())  # however it wraps


def test_help_and_the_gym_envs_start_without_loading_torch():
    # torch, tensordict and TorchRL take seconds to import: `qexplore --help`, `qexplore
    # worlds` and a Gymnasium user's `import qexplore` need none of them.
    commands = [
        "worlds",
        "rollout",
        "collect",
        "pretrain",
        "train",
        "reproduce",
        "evaluate",
        "compare",
        "play",
    ]
    code = (
        "import contextlib, io, sys, qexplore.cli, qexplore.envs\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    qexplore.cli.main(['worlds'])\n"
        f"    for command in ([], *([name] for name in {commands!r})):\n"
        "        with contextlib.suppress(SystemExit):\n"
        "            qexplore.cli.main([*command, '--help'])\n"
        "print(sorted(m for m in ('torch', 'tensordict', 'torchrl') if m in sys.modules))"
    )
    loaded = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    ).stdout
    assert loaded.strip() == "[]"
    # ... and the TorchRL adapter is still there when asked for.
    from qexplore.envs import CorridorEnv
    from qexplore.envs.torchrl_env import CorridorEnv as defined

    assert CorridorEnv is defined


@pytest.mark.parametrize(
    "command, message",
    [
        (["train", "optim.lrr=1"], "Unknown config key(s) ['optim.lrr']"),
        (["train", "--world", "nowhere"], "Unknown world 'nowhere'"),
        (["train", "--preset", "fast"], "Unknown preset 'fast'"),
        (["train", "buffer.batch_size=6000"], "buffer.batch_size=6000: must be between 1 and"),
        (["train", "--resume", "nowhere"], "'nowhere' does not exist or is not a folder"),
        (["train", "--resume", "."], ". is not a qexplore run folder (no config.yaml): name the"),
        (["reproduce", "optim.lr=-1"], "optim.lr=-1.0: must be > 0"),
        (["reproduce", "--worlds", "nowhere"], "Unknown world 'nowhere'"),
        (["evaluate", "nowhere"], "'nowhere' does not exist"),
        (["play", "nowhere"], "'nowhere' does not exist"),
    ],
)
def test_bad_configs_and_paths_are_refused_before_torch_loads(command, message):
    # Loading torch takes seconds: a typo is refused at once, before torch is imported.
    done = main_in_a_fresh_process(command)
    assert done.split("\n")[0] == "2 False"
    assert message in done


@pytest.mark.parametrize("set_by_user", [None, "DEBUG"])
def test_torchrl_logs_warnings_only_unless_the_user_asks(set_by_user, monkeypatch, capsys):
    # At INFO, TorchRL prints each replay storage and resume point through the progress bars.
    monkeypatch.setenv("RL_LOGGING_LEVEL", set_by_user or "")  # restored afterwards ...
    if set_by_user is None:
        monkeypatch.delenv("RL_LOGGING_LEVEL")  # ... also to not set at all
    assert main(["worlds"]) == 0
    assert os.environ["RL_LOGGING_LEVEL"] == (set_by_user or "WARNING")


def test_train_prints_the_resolved_config_that_it_would_train_with(tmp_path, capsys):
    from qexplore.config import load_config

    assert (
        main(
            [
                "train",
                "--print-config",
                "--preset",
                "tuned",
                "--world",
                "straight",
                "optim.lr=3e-4",
                f"logger.run_dir={tmp_path}",
            ]
        )
        == 0
    )
    printed = tmp_path / "printed.yaml"
    printed.write_text(capsys.readouterr().out)
    expected, _ = load_config(
        "tuned", ["env.world=straight", "optim.lr=3e-4", f"logger.run_dir={tmp_path}"]
    )
    assert load_config(printed)[0] == expected
    assert list(tmp_path.iterdir()) == [printed]  # nothing trained


def test_rollout_summary(capsys):
    assert (
        main(["rollout", "--world", "straight", "--episodes", "2", "--size", "80x60", "--quiet"])
        == 0
    )
    out = capsys.readouterr().out
    assert "| world | episode | steps | return | end |" in out and "mean steps" in out


def test_straight_rollout_reaches_the_end_wall_and_jitters_along_the_heading_if_asked(capsys):
    # The paper's straight corridor: 30 rewarded steps, then the end wall's -50.
    assert (
        main(
            ["rollout", "--policy", "straight", "--world", "straight", "--episodes", "2", "--quiet"]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "| straight | 0 | 31 | -20 | depth |" in out and "| straight | 1 | 31 | -20 |" in out
    assert "most common returns: -20 in 2" in out and "(on the world axes)" in out
    assert (
        main(
            [
                "rollout",
                "--policy",
                "straight",
                "--world",
                "straight",
                "--episodes",
                "4",
                "--start-jitter",
                "0",
                "0",
                "--start-jitter-along",
                "0.3",
                "--quiet",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "(0.3 m along the start heading)" in out and "-20 in 4" not in out


def test_expert_rollout_over_several_worlds_counts_the_survivors(capsys):
    assert (
        main(
            [
                "rollout",
                "--policy",
                "expert",
                "--world",
                "circular",
                "heldout:1",
                "--episodes",
                "1",
                "--max-steps",
                "40",
                "--size",
                "80x60",
                "--start-jitter",
                "0.1",
                "0.1",
                "--quiet",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "| circular | 0 | 40 | 40 | step cap |" in out
    assert "| procedural:1000000 | 0 | 40 |" in out
    assert "reached the step cap in 2 of 2 episodes" in out


def test_rollout_rejects_a_bad_world_list(capsys):
    assert main(["rollout", "--world", "heldout:0", "--quiet"]) == 2
    assert "heldout:N with N >= 1" in capsys.readouterr().err


def test_bad_size_is_rejected():
    with pytest.raises(SystemExit):
        main(["rollout", "--size", "big"])


@pytest.mark.parametrize("flag", ["--episodes", "--max-steps"])
def test_rollout_needs_at_least_one_episode_and_step(flag, capsys):
    with pytest.raises(SystemExit):
        main(["rollout", flag, "0"])
    assert "must be at least 1, got 0" in capsys.readouterr().err


@pytest.mark.parametrize(
    "command",
    [
        ["evaluate", "run", "--episodes"],
        ["evaluate", "run", "--max-steps"],
        ["compare", "--episodes"],
        ["compare", "--max-steps"],
        ["compare", "--workers"],
        ["play", "run", "--max-steps"],
        ["reproduce", "--workers"],
        ["worlds", "--pixels"],
        ["pretrain", "--epochs"],
        ["pretrain", "--eval-frames"],
    ],
)
def test_every_count_option_needs_at_least_one(command, capsys):
    with pytest.raises(SystemExit):
        main([*command, "0"])
    assert "must be at least 1, got 0" in capsys.readouterr().err


def test_version_names_qexplore_and_the_libraries_it_runs_on(capsys):
    from importlib.metadata import version

    import qexplore

    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"qexplore {qexplore.__version__} (") and out.count("\n") == 1
    for name in ("torch", "torchrl", "pybullet"):
        assert f"{name} {version(name)}" in out


def test_importing_qexplore_hides_pybullets_banner_and_keeps_stderr():
    code = "import sys, qexplore; print('still here', file=sys.stderr)"
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert "pybullet build time" not in done.stderr
    assert "still here" in done.stderr
    shown = subprocess.run(
        [sys.executable, "-c", "import pybullet"],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    assert "pybullet build time" in shown.stderr  # the comparison can see the banner


def test_python_m_qexplore_runs_the_command():
    done = subprocess.run(
        [sys.executable, "-m", "qexplore", "--version"], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0 and done.stdout.startswith("qexplore ")


def test_a_missing_optional_package_is_an_error_line_not_a_traceback(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import raises ImportError
    assert main(["play", str(tmp_path), "--out", str(tmp_path / "x.mp4")]) == 2
    err = capsys.readouterr().err
    assert "error: MP4 videos need imageio-ffmpeg" in err and "Traceback" not in err


def _fake_run(folder, config="valid"):
    """A run folder's config.yaml (``None``: none) and an empty checkpoint: never loaded."""
    from qexplore.config import dump_config, load_config

    (folder / "checkpoints").mkdir(parents=True)
    (folder / "checkpoints" / "iter_000001.pt").write_bytes(b"")
    if config == "valid":
        dump_config(load_config("paper", ["env.world=straight"])[0], folder / "config.yaml")
    elif config is not None:
        (folder / "config.yaml").write_text(config)
    return str(folder)


def test_every_refusal_of_bad_input_comes_before_torch_loads(tmp_path):
    # Each refusal is given before torch (and PyBullet's trainers) load, which takes 5-11 s.
    run, bad, bare = (
        _fake_run(tmp_path / "run"),
        _fake_run(tmp_path / "bad", "env: [a"),
        _fake_run(tmp_path / "bare", None),
    )
    for name in ("old.gif", "old.pt"):
        (tmp_path / name).write_bytes(b"")
    (tmp_path / "data").mkdir()
    from qexplore.config import dump_config, load_config

    remembers = _fake_run(tmp_path / "remembers", None)  # reads its last command: no mirror
    dump_config(
        load_config("paper", ["env.world=straight", "model.previous_action=true"])[0],
        tmp_path / "remembers" / "config.yaml",
    )
    (tmp_path / "plan.yaml").write_text("seeds: [0]\npolicies: {a: {preset: tunned}}\n")
    cases = [
        (
            ["train", "--world", "straight", f"logger.run_dir={tmp_path}", "logger.name=run"],
            "run exists already; pass --overwrite to replace it or --out DIR",
        ),
        (["train", "--world", "straight", "--out", run], "run exists already"),
        (["train", "--resume", bad], "The run config"),
        (["evaluate", run, "--world", "nosuchworld"], "Unknown world 'nosuchworld'"),
        (["evaluate", bare], "is not a qexplore run folder (no config.yaml)"),
        (["evaluate", bad], f"The run config {bad}/config.yaml is not valid YAML (put back"),
        (["play", run, "--world", "nosuchworld"], "Unknown world 'nosuchworld'"),
        (
            ["play", run, "--out", str(tmp_path / "old.gif")],
            "old.gif exists already; pass --overwrite to replace it",
        ),
        (["rollout", "--worlds", "nosuchworld"], "Unknown world 'nosuchworld'"),
        (["rollout", "--worlds", "heldout:0"], "heldout:N with N >= 1"),
        (["compare", "--worlds", "nosuchworld", "--out", str(tmp_path / "c")], "Unknown world"),
        (["collect", "--worlds", "nowhere", "--out", str(tmp_path / "d")], "Unknown world"),
        (["collect", "--out", str(tmp_path / "data")], "data exists already; pass --overwrite"),
        (["pretrain", "--out", str(tmp_path / "old.pt")], "old.pt exists already"),
        (["validate", bare], "no config.yaml"),
        (["evaluate", remembers, "--mirror"], "cannot be driven mirrored (it reads its last"),
        (
            ["compare", "--runs", bare, "--worlds", "circular", "--out", str(tmp_path / "c")],
            "is not a trained run folder",
        ),
        (
            [
                "compare",
                "--runs",
                remembers,
                "--worlds",
                "circular",
                "--mirror",
                "on",
                "--out",
                str(tmp_path / "c"),
            ],
            "cannot be driven mirrored",
        ),
        (
            ["compare", "--plan", str(tmp_path / "none.yaml"), "--out", str(tmp_path / "c")],
            "none.yaml' does not exist",
        ),
        (
            ["compare", "--plan", str(tmp_path / "plan.yaml"), "--out", str(tmp_path / "c")],
            "Unknown preset 'tunned' (did you mean 'tuned'?)",
        ),
        (
            ["pretrain", "--data", str(tmp_path / "data"), "--out", str(tmp_path / "new.pt")],
            "is not a qexplore dataset folder (no dataset.json)",
        ),
    ]
    code = (
        "import contextlib, io, sys, qexplore.cli\n"
        f"for command, _ in {cases!r}:\n"
        "    err = io.StringIO()\n"
        "    with contextlib.redirect_stderr(err):\n"
        "        try:\n"
        "            status = qexplore.cli.main(command)\n"
        "        except SystemExit as stop:  # an option argparse does not know\n"
        "            status = stop.code\n"
        "    print(status, 'torch' in sys.modules, err.getvalue().replace('\\n', ' '))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300
    ).stdout.splitlines()
    wrong = [
        (command[:2], line[:300])
        for (command, message), line in zip(cases, done, strict=True)
        if not line.startswith("2 False ") or message not in line or "Preset 'config'" in line
    ]
    assert wrong == []
    assert not (tmp_path / "c").exists() and not (tmp_path / "d").exists()


@pytest.mark.parametrize(
    "command, hint",
    [
        (["rollout", "--worlds", "circ"], "Unknown world 'circ' (did you mean 'circular'?)"),
        (["train", "--world", "circ"], "Unknown world 'circ' (did you mean 'circular'?)"),
        (["train", "--preset", "tunned"], "Unknown preset 'tunned' (did you mean 'tuned'?)"),
        (["train", "collector.iteratons=5"], "(did you mean 'collector.iterations'?)"),
        (["train", "colector.iterations=5"], "(did you mean 'collector'?)"),
    ],
)
def test_a_mistyped_name_gets_a_suggestion(command, hint, capsys):
    assert main(command) == 2
    assert hint in capsys.readouterr().err


def test_a_name_like_none_gets_no_suggestion(capsys):
    assert main(["rollout", "--worlds", "nowhere"]) == 2
    assert "did you mean" not in capsys.readouterr().err


def _parsed(argv):
    from qexplore.cli.overrides import overrides_first
    from qexplore.cli.parser import build_parser

    parser = build_parser()
    return parser.parse_args(overrides_first(parser, argv))


def test_an_override_after_a_list_option_is_an_override():
    # An override after a list option (--worlds) is an override, not one more world.
    args = _parsed(
        [
            "reproduce",
            "--worlds",
            "straight",
            "collector.iterations=5",
            "--seeds",
            "0",
            "1",
            "optim.lr=1e-4",
            "--quiet",
            "seed=3",
        ]
    )
    assert args.worlds == ["straight"] and args.seeds == [0, 1]
    assert args.overrides == ["collector.iterations=5", "optim.lr=1e-4", "seed=3"]
    args = _parsed(["train", "a.b=1", "--quiet", "c=2", "--preset", "x=y.yaml"])
    assert args.overrides == ["a.b=1", "c=2"] and args.preset == "x=y.yaml"  # an option's value
    assert _parsed(["reproduce", "--worlds", "straight", "--", "k=v"]).overrides == ["k=v"]
    assert _parsed(["evaluate", "a=b", "--world", "straight"]).run == "a=b"  # a path there


def test_reproduce_reads_an_override_after_worlds_as_a_config_key(tmp_path, capsys):
    assert (
        main(["reproduce", "--worlds", "straight", "collector.iteratons=5", "--out", str(tmp_path)])
        == 2
    )
    err = capsys.readouterr().err
    assert "Unknown config key(s) ['collector.iteratons']" in err and "Unknown world" not in err


def test_compare_takes_no_override_in_its_world_list(capsys):
    with pytest.raises(SystemExit):
        main(["compare", "--worlds", "straight", "collector.iterations=5"])
    assert "unrecognized arguments: collector.iterations=5" in capsys.readouterr().err


def test_train_out_names_the_run_folder(tmp_path, capsys):
    import yaml

    assert main(["train", "--print-config", "--out", str(tmp_path / "mine")]) == 0
    logger = yaml.safe_load(capsys.readouterr().out)["logger"]
    assert (logger["run_dir"], logger["name"]) == (str(tmp_path), "mine")
    assert main(["train", "--out", str(tmp_path / "mine"), "logger.name=other"]) == 2
    assert "--out" in capsys.readouterr().err
    assert main(["train", "--resume", str(tmp_path), "--out", str(tmp_path / "x")]) == 2
    assert "--seed, --out or --overwrite" in capsys.readouterr().err


def test_old_flag_spellings_still_parse_and_stay_out_of_help(capsys):
    old = _parsed(
        [
            "rollout",
            "--world",
            "straight",
            "circular",
            "--start-jitter",
            "0.1",
            "0.2",
            "--start-jitter-along",
            "0",
        ]
    )
    new = _parsed(
        [
            "rollout",
            "--worlds",
            "straight",
            "circular",
            "--jitter",
            "0.1",
            "0.2",
            "--jitter-along",
            "0",
        ]
    )
    assert old == new
    with pytest.raises(SystemExit):
        main(["rollout", "--help"])
    assert "--start-jitter" not in capsys.readouterr().out


@pytest.mark.parametrize(
    "command, default",
    [
        (["rollout"], "(default: (0.0, 0.0))"),
        (["evaluate", "run"], "(default: (0.1, 0.1))"),
        (["play", "run"], "(default: the run's training env's)"),
        (["play", "run"], "(default: play.gif in the run folder)"),
        (["collect"], "(default: runs/pretrain/dataset)"),
    ],
)
def test_help_states_the_jitter_and_output_defaults(command, default, capsys):
    with pytest.raises(SystemExit):
        main([command[0], "--help"])
    assert default in " ".join(capsys.readouterr().out.split())


def test_play_writes_into_the_run_folder_and_never_replaces_a_file_unasked(tmp_path, capsys):
    run = _fake_run(tmp_path / "run")
    (tmp_path / "run" / "play.gif").write_bytes(b"kept")
    assert main(["play", run]) == 2
    assert f"{run}/play.gif exists already; pass --overwrite" in capsys.readouterr().err
    assert (tmp_path / "run" / "play.gif").read_bytes() == b"kept"
    assert main(["play", run, "--overwrite"]) == 2  # goes on to the (empty) checkpoint
    assert "exists already" not in capsys.readouterr().err


def test_worlds_draw_replaces_pngs_only_with_overwrite(tmp_path, capsys):
    (tmp_path / "circular.png").write_bytes(b"kept")
    command = ["worlds", "--draw", "straight", "circular", "--out", str(tmp_path), "--pixels", "60"]
    assert main(command) == 2
    assert "circular.png exists already; pass --overwrite" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["circular.png"]  # none drawn
    assert main([*command, "--overwrite"]) == 0
    assert (tmp_path / "circular.png").read_bytes()[:4] == b"\x89PNG"


def test_collect_replaces_only_a_dataset_and_only_with_overwrite(tmp_path, capsys):
    other = tmp_path / "notes"
    other.mkdir()
    assert main(["collect", "--out", str(other), "--overwrite"]) == 2
    assert "not a qexplore dataset folder" in capsys.readouterr().err and other.is_dir()
    out = str(tmp_path / "data")
    command = ["collect", "--worlds", "straight", "--frames", "4", "--out", out, "--quiet"]
    assert main(command) == 0
    first = (tmp_path / "data" / "dataset.json").read_text()
    assert main([*command, "--seed", "5"]) == 2
    assert "exists already; pass --overwrite" in capsys.readouterr().err
    assert main([*command, "--seed", "5", "--overwrite"]) == 0
    assert (tmp_path / "data" / "dataset.json").read_text() != first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data", "notes"]
