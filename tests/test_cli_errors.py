"""An argument no option takes is the error of the subcommand given, with its own usage."""

import pytest

from qexplore.cli import main


@pytest.mark.parametrize(
    "argv, command, token",
    [
        (["rollout", "--worlds", "circular", "env.noise=true"], "rollout", "env.noise=true"),
        (["compare", "--runs", "zoo:procedural", "seed=3"], "compare", "seed=3"),
        (["evaluate", "zoo:procedural", "--noise", "maybe"], "evaluate", "maybe"),
    ],
)
def test_an_unknown_argument_names_the_subcommand(capsys, argv, command, token):
    with pytest.raises(SystemExit) as stopped:
        main(argv)
    assert stopped.value.code == 2
    err = capsys.readouterr().err
    assert f"qexplore {command}: error: unrecognized arguments: {token}" in err
    assert f"usage: qexplore {command} " in err
    assert "{worlds,rollout" not in err  # not the whole program's usage
    takes_overrides = "=" not in token
    assert (
        "takes no KEY=VALUE config overrides (only train and reproduce do)" in err
    ) is not takes_overrides


def test_train_still_takes_its_overrides_anywhere(capsys):
    assert main(["train", "--print-config", "optim.lr=1e-3", "--seed", "4"]) == 0
    printed = capsys.readouterr().out
    assert "lr: 0.001" in printed and "seed: 4" in printed
