"""Facts the docs state about the code, tied to it: the checkpoint format version and the number of
methods each ``reproduce`` experiment runs."""

import importlib.util
import re
from pathlib import Path
from types import ModuleType

from groupps import checkpoint
from groupps.experiments.reproduce import EXPERIMENTS
from groupps.experiments.scaling import FAMILIES, STUDIES, methods

ROOT = Path(__file__).parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
TEXT = {page.name: " ".join(page.read_text().split()) for page in PAGES}  # lines joined


def script(name: str) -> ModuleType:
    """The module of ``scripts/<name>.py``, which is not a package."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def method_count(name: str) -> int:
    if name in EXPERIMENTS:
        return len(EXPERIMENTS[name].methods)
    (count,) = {len(methods(FAMILIES[family][1])) for family in STUDIES[name]}
    return count


def test_every_stated_checkpoint_format_version_is_the_one_written():
    stated = [
        (page, int(v)) for page, text in TEXT.items() for v in re.findall(r"format version (\d+)", text)
    ]
    assert stated, "the docs state the format version somewhere"
    assert [s for s in stated if s[1] != checkpoint.VERSION] == []


def test_every_stated_method_count_of_an_experiment_is_the_one_it_runs():
    pattern = r"reproduce (\w+)[^.;]{0,80}?\b(\d+) methods"
    stated = [(page, name, int(n)) for page, text in TEXT.items() for name, n in re.findall(pattern, text)]
    assert stated, "the docs state a method count somewhere"
    assert [s for s in stated if s[2] != method_count(s[1])] == []


def test_the_exploration_pages_tables_are_the_generated_ones():
    module = script("profile_table")
    page = (ROOT / "docs" / "exploration.md").read_text()
    start = page.index(module.START) + len(module.START)
    assert page[start : page.index(module.END, start)] == "\n" + module.table()
    for name in (
        "ablation-exploration-final.md",
        "ablation-exploration-1000-final.md",
        "ablation-exploration-synergy-60-synergy-120-final.md",
        "ablation-latent-dim-final.md",
        "ablation-latent-dim-synergy-60-synergy-120-final.md",
        "ablation-latent-dim-default-final.md",
        "ablation-latent-dim-default-synergy-60-synergy-120-final.md",
        "ablation-latent-dim-default-valley-36-valley-72-final.md",
        "ablation-latent-dim-default-valley-36-valley-72-angles.md",
        "ablation-latent-dim-default-bimanual-50-final.md",
    ):
        assert (ROOT / "benchmarks" / "results" / name).read_text().strip() in page, name


def test_the_locomotion_pages_ars_table_and_verdicts_are_generated_from_the_summary():
    from groupps.experiments.store import read_csv

    module = script("summary_table")
    rows = read_csv(ROOT / "benchmarks" / "results" / "locomotion-ars-budgets-summary.csv")
    page = (ROOT / "docs" / "locomotion.md").read_text()
    assert module.locomotion_table(rows) in page
    assert module.ars_verdicts(rows) in page
    assert any(r["algorithm"] == "ars" for r in rows)
    assert (ROOT / "benchmarks" / "results" / "halfcheetah-start.md").read_text().strip() in page
    assert (ROOT / "benchmarks" / "results" / "ars-reproduction.md").read_text().strip() in page
    assert (ROOT / "benchmarks" / "results" / "ars-original.md").read_text().strip() in page
    assert (ROOT / "benchmarks" / "results" / "ars-original-frozen-mean.md").read_text().strip() in page
    assert (ROOT / "benchmarks" / "results" / "ars-lockstep.md").read_text().strip() in page
    hopper = read_csv(ROOT / "benchmarks" / "results" / "hopper-shift-summary.csv")
    assert module.locomotion_table(hopper) in page
    assert module.ars_verdicts(hopper) in page


def test_the_valley_pages_ablation_tables_are_the_results_files():
    page = (ROOT / "docs" / "valley.md").read_text()
    for name in (
        "ablation-progress-valley-36-valley-72-final.md",
        "ablation-progress-synergy-60-synergy-120-final.md",
        "ablation-progress-final.md",
        "ablation-progress-300-valley-144-final.md",
        "ablation-progress-300-valley-36-valley-72-final.md",
        "ablation-progress-valley-36-valley-72-angles.md",
        "ablation-progress-300-valley-36-valley-72-angles.md",
        "valley-oracle.md",
        "valley-information.md",
        "flat-share.md",
        "flat-share-0.1.md",
        "flat-share-0.1-seeds10-19.md",
        "valley-groups.md",
        "valley-groups-factors.md",
        "flat-share-0.1-1000.md",
        "flat-gate.md",
        "ablation-flat-factors-final.md",
        "ablation-flat-factors-synergy-60-synergy-120-final.md",
        "ablation-flat-factors-valley-36-valley-72-final.md",
        "ablation-evidence-t-final.md",
        "valley-walls.md",
        "uninformative-returns.md",
        "ablation-evidence-t-valley-36-valley-72-final.md",
        "ablation-evidence-t-synergy-60-synergy-120-final.md",
        "ablation-flat-factors-valley-144-final.md",
        "ablation-flat-factors-valley-36-valley-72-angles.md",
        "ablation-flat-factors-valley-144-angles.md",
        "ablation-flat-factors-300-valley-36-valley-72-final.md",
        "ablation-flat-factors-300-valley-144-final.md",
        "ablation-flat-factors-300-valley-36-valley-72-angles.md",
        "ablation-flat-factors-300-valley-144-angles.md",
        "ablation-flat-factors-1000-final.md",
    ):
        assert (ROOT / "benchmarks" / "results" / name).read_text().strip() in page, name


def test_the_valley_pages_family_tables_are_generated_from_the_summaries():
    from groupps.experiments.store import read_csv

    module = script("summary_table")
    page = (ROOT / "docs" / "valley.md").read_text()
    for name in ("valley-summary.csv", "valley-cmaes-mirrored-sepcma-mirrored-vkdcma-mirrored-summary.csv"):
        assert module.scaling_table(read_csv(ROOT / "benchmarks" / "results" / name)) in page, name
    assert (ROOT / "benchmarks" / "results" / "valley-start.md").read_text().strip() in page
    factors_fig4 = read_csv(
        ROOT / "benchmarks" / "results" / "fig4-groups-factors-pepper-factors-summary.csv"
    )
    assert module.experiment_table(factors_fig4) in page
    leglift = script("leglift_table")
    assert leglift.table(ROOT / "benchmarks" / "results" / "leglift-groups-factors-pepper-factors") in page
    for name in ("fig5-groups-factors-summary.csv", "fig6-groups-factors-summary.csv"):
        assert module.experiment_table(read_csv(ROOT / "benchmarks" / "results" / name)) in page, name
    factors_valleys = read_csv(
        ROOT / "benchmarks" / "results" / "valley-groups-factors-pepper-factors-summary.csv"
    )
    assert module.scaling_table(factors_valleys) in page


def test_the_fig4_pages_tables_are_generated_from_the_summaries():
    from groupps.experiments.store import read_csv

    module = script("summary_table")
    page = (ROOT / "docs" / "fig4.md").read_text()
    for name in (
        "fig4-summary.csv",
        "fig4-groups-es-pepper-es-summary.csv",
        "fig4-cmaes-mirrored-sepcma-mirrored-vkdcma-mirrored-summary.csv",
    ):
        assert module.experiment_table(read_csv(ROOT / "benchmarks" / "results" / name)) in page, name


def test_the_groups_pages_tables_are_generated_from_the_summaries():
    from groupps.experiments.store import read_csv

    module = script("summary_table")
    page = (ROOT / "docs" / "groups.md").read_text()
    fig5 = ("", "groups-es-", "groups-progress-", "groups-curvature-", "groups-unmirrored-")
    fig6 = ("", "groups-es-", "groups-unmirrored-")
    for name in [*(f"fig5-{p}summary.csv" for p in fig5), *(f"fig6-{p}summary.csv" for p in fig6)]:
        assert module.experiment_table(read_csv(ROOT / "benchmarks" / "results" / name)) in page, name
