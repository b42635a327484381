"""The command line's profile choice: one profile for every algorithm of a sweep, or one per
algorithm, so that a new GrouPS profile runs beside every peer in its own settings.

    default                      every algorithm's default profile
    paper                        every algorithm's paper profile
    groups=memory                GrouPS's memory profile, every other algorithm's default
    paper,groups=rotation        GrouPS's rotation profile, every other algorithm's paper profile

Whether the chosen profile exists for an algorithm is checked with the run
([`check`][groupps.experiments.runner.RunSpec.check]), naming the profiles it has.
"""

from __future__ import annotations

from groupps.algorithms import ALGORITHMS
from groupps.names import unknown_name


def profile_for(choice: str, algorithm: str) -> str:
    """The profile that ``choice`` gives ``algorithm``; ``ValueError`` naming the problem for a
    choice with an unknown algorithm, an algorithm named twice or two base profiles."""
    base, by_algorithm = "default", {}
    bases = 0
    for item in choice.split(","):
        name, has_algorithm, profile = (part.strip() for part in item.partition("="))
        if not has_algorithm:
            base, bases = name, bases + 1
            continue
        if name not in ALGORITHMS:
            raise unknown_name("algorithm", name, ALGORITHMS, f" in --profile {choice!r}")
        if name in by_algorithm:
            raise ValueError(f"--profile {choice!r} names algorithm {name!r} twice")
        by_algorithm[name] = profile
    if bases > 1:
        raise ValueError(f"--profile {choice!r} has {bases} profiles for every algorithm; give one at most")
    if any(not p for p in (base, *by_algorithm.values())):
        raise ValueError(f"--profile {choice!r} has an empty profile name")
    return by_algorithm.get(algorithm, base)
