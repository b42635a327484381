"""How much of GrouPS's final exploration lies in its latent factors, over the finished runs of sweep
folders (run on demand).

For every GrouPS run of every sweep folder given (written by ``groupps run`` or ``groupps
reproduce``), the final policy's share of the exploration's variance that W holds, tr(W W^T) against
tr(W W^T) plus the sum over the action dimensions of the noise variances 1/tau, and the share of
W's own variance in its largest factor; printed per profile and grouping as the range over seeds::

    groupps reproduce fig4 --out runs/fig4
    python benchmarks/latent_share.py runs/fig4 [more sweep folders ...]
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np
from group_coupling import groups_policies


def shares(policy: dict[str, np.ndarray]) -> tuple[float, float]:
    """(W's share of the exploration's variance, the largest factor's share of W's) of a final
    policy with W (D, K), tau (G,) and group_of (D,)."""
    w, tau, group_of = policy["W"], policy["tau"], policy["group_of"].astype(int)
    latent = float(np.trace(w @ w.T))
    singular = np.linalg.svd(w, compute_uv=False)
    top = float(singular[0] ** 2 / np.sum(singular**2)) if latent > 0 else 0.0
    return latent / (latent + float(np.sum(1.0 / tau[group_of]))), top


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", type=Path, help="sweep folders")
    found: dict[tuple[str, str, str], list[tuple[float, float]]] = defaultdict(list)
    for folder in parser.parse_args().folders:
        for key, policies in groups_policies(folder).items():
            found[key] += [shares(policy) for policy in policies]
    for (task, profile, grouping), values in sorted(found.items()):
        latent, top = np.array(values).T
        print(
            f"{task} {profile} {grouping}: {len(values)} runs, W holds {latent.min():.0%} to "
            f"{latent.max():.0%} of the exploration's variance, its largest factor {top.min():.0%} to "
            f"{top.max():.0%} of W's"
        )


if __name__ == "__main__":
    main()
