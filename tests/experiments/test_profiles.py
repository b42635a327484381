"""The command line's profile choice: one for every algorithm, or one per algorithm beside the
others' default (or a named base), and each malformed choice refused by name."""

import re

import pytest

from groupps.cli import main
from groupps.experiments.profiles import profile_for
from groupps.experiments.reproduce import experiment, specs
from groupps.experiments.runner import check_sweep


@pytest.mark.parametrize(
    ("choice", "groups", "cmaes"),
    [
        ("default", "default", "default"),
        ("paper", "paper", "paper"),
        ("groups=memory", "memory", "default"),
        ("paper, groups=rotation", "rotation", "paper"),
        ("cmaes=paper,groups=adaptive", "adaptive", "paper"),
    ],
)
def test_a_choice_gives_each_algorithm_its_profile(choice, groups, cmaes):
    assert (profile_for(choice, "groups"), profile_for(choice, "cmaes")) == (groups, cmaes)


@pytest.mark.parametrize(
    ("choice", "message"),
    [
        ("grups=memory", "unknown algorithm 'grups' in --profile 'grups=memory' (did you mean 'groups'?)"),
        ("groups=memory,groups=adaptive", "names algorithm 'groups' twice"),
        ("paper,default", "has 2 profiles for every algorithm; give one at most"),
        ("groups=", "has an empty profile name"),
    ],
)
def test_malformed_choices_are_refused_by_name(choice, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        profile_for(choice, "groups")


def test_fig4_runs_a_new_groups_profile_beside_every_peers_default():
    runs = specs(experiment("fig4"), seeds=1, iterations=2, profile="groups=memory")
    profiles = {(r.algorithm, r.profile) for r in runs}
    assert {p for a, p in profiles if a == "groups"} == {"memory"}
    assert {p for a, p in profiles if a != "groups"} == {"default"}
    check_sweep(runs)  # every profile exists for its algorithm
    with pytest.raises(ValueError, match="unknown profile 'memory'"):
        check_sweep(specs(experiment("fig4"), seeds=1, iterations=2, profile="memory"))  # not for CMA-ES


def test_the_command_line_refuses_a_profile_an_algorithm_lacks(tmp_path, capsys):
    out = tmp_path / "fig4"
    assert (
        main(
            [
                "reproduce",
                "fig4",
                "--seeds",
                "1",
                "--iterations",
                "1",
                "--profile",
                "pepper=rotation",
                "--out",
                str(out),
            ]
        )
        == 2
    )
    assert "unknown profile 'rotation'" in capsys.readouterr().err
    assert not out.exists()
