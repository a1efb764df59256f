"""The scoreboard gathers what the chapters record, and says what is missing."""
import json
from pathlib import Path

import pytest

from erl_lite import scoreboard


@pytest.fixture
def store(tmp_path, monkeypatch):
    monkeypatch.setenv("ERL_RUN_DIR", str(tmp_path))
    return tmp_path


def test_a_claim_without_seeds_reproduces_only_if_every_check_holds():
    assert scoreboard.all_hold([True, True]) == "reproduces"
    assert scoreboard.all_hold([True, False]) == "does not reproduce"  # no "partly"
    assert scoreboard.all_hold([False, False]) == "does not reproduce"
    assert "partly" not in scoreboard.STATUSES
    with pytest.raises(ValueError):
        scoreboard.all_hold([])
    with pytest.raises(ValueError, match="unknown status"):
        scoreboard.record("fig3", "partly", "x", budget="book")


def test_record_is_written_per_budget_and_gathered(store):
    shown = scoreboard.record("fig3", "does not reproduce", "rank 0.99, 0.97 and 0.60", budget="book")
    assert "Figure 3: does not reproduce" in shown.data
    saved = json.loads(Path(store, "scoreboard", "book", "fig3.json").read_text())
    assert saved["status"] == "does not reproduce" and saved["chapter"] == "06_progression"
    book = scoreboard.table("book")
    row = next(r for r in book.splitlines() if r.startswith("| Figure 3 |"))
    assert "**no**" in row and "<06_progression>" in row
    assert "**Figure 3: no.** rank 0.99, 0.97 and 0.60" in scoreboard.details("book")
    # another budget does not see it
    smoke = scoreboard.table("smoke")
    assert "**not recorded**" in next(r for r in smoke.splitlines() if r.startswith("| Figure 3 |"))
    counts = scoreboard.counts("book")
    assert counts["does not reproduce"] == 1 and counts["reproduces"] == 0
    assert counts["not tested"] == sum(c.chapter is None and not c.own for c in scoreboard.CLAIMS.values())
    scoreboard.record("allo", "inconclusive", "cosines", budget="book", seeds="0-2", interval="[0.9, 1.0]")
    assert scoreboard.counts("book") == counts and scoreboard.counts("book", own=True)["inconclusive"] == 1
    row = next(r for r in scoreboard.table("book", own=True).splitlines() if r.startswith("| Baseline: ALLO |"))
    assert "**inconclusive**" in row
    text = scoreboard.details("book", own=True)
    assert "*Seeds and interval:* 0-2; [0.9, 1.0]" in text and scoreboard.COMPUTED in text


def test_every_claim_has_one_row_and_untested_claims_say_so(store):
    rows = scoreboard.table("book").splitlines()[2:] + scoreboard.table("book", own=True).splitlines()[2:]
    assert len(rows) == len(scoreboard.CLAIMS)
    assert not any(r.startswith("| Baseline: ALLO |") for r in scoreboard.table("book").splitlines())
    for key, claim in scoreboard.CLAIMS.items():
        if claim.chapter is None:
            assert any(r.startswith(f"| {claim.label} |") and "**not tested**" in r for r in rows)


def test_bad_input_is_refused_and_nothing_written(store):
    with pytest.raises(ValueError, match="unknown claim"):
        scoreboard.record("fig99", "reproduces", "x", budget="book")
    with pytest.raises(ValueError, match="unknown status"):
        scoreboard.record("fig3", "maybe", "x", budget="book")
    assert not Path(store, "scoreboard").exists()


def test_every_chapter_named_exists():
    book = Path(__file__).resolve().parents[1] / "book"
    for claim in scoreboard.CLAIMS.values():
        if claim.chapter is not None:
            assert (book / f"{claim.chapter}.ipynb").is_file(), claim.chapter


def test_the_scoreboard_page_executes_after_every_chapter_it_reads():
    # Jupyter Book (Sphinx) and pytest both execute the pages in the order of their names
    root = Path(__file__).resolve().parents[1]
    toc = (root / "_toc.yml").read_text()
    assert "book/scoreboard" in toc and (root / "book" / "scoreboard.ipynb").is_file()
    pages = sorted(p.stem for p in (root / "book").glob("*.ipynb"))
    assert pages[-1] == "scoreboard"


def test_chapter_results_lists_that_chapters_records_only(store):
    scoreboard.record("fig9", "inconclusive", "reach 99% vs 100%", budget="book")
    scoreboard.record("fig3", "reproduces", "rank 0.99", budget="book")
    text = scoreboard.chapter_results("07_ablations", "book")
    assert "Figure 9: inconclusive" in text and "reach 99% vs 100%" in text and "Figure 3" not in text
    with pytest.raises(ValueError, match="no record"):
        scoreboard.chapter_results("08_evaluation", "book")


def test_a_record_read_from_results_names_its_commit_and_machine():
    from erl_lite.experiments import results_dir

    prov = json.loads((results_dir() / "antmaze/erl-ppo-s0/provenance.json").read_text())["segments"][-1]
    text = scoreboard.stored_source("antmaze/erl-ppo-s0")
    assert f"commit `{prov['git_commit'][:7]}`" in text and f"{prov['machine']['cores']} cores" in text
    assert "no provenance" in scoreboard.stored_source("no/such/folder")



def test_a_stored_study_decides_the_row_and_the_build_follows_it(store, monkeypatch):
    from erl_lite.evaluate import stability
    from erl_lite.evaluate import verdict as V

    pooled = V.rate_verdict([True] * 18 + [False] * 2)
    monkeypatch.setattr(stability, "study_verdict", lambda figure, budget, build=None: dict(
        status=pooled.status, checks={"umaze": pooled}, variations="seeds 0-9 under AVX2 kernels",
        source="read from `results/stability` (commit `abcdef0`)") if figure == "fig3" else None)
    shown = scoreboard.record("fig3", "inconclusive", "4 of 5", budget="book", seeds="5", study="fig3")
    assert "Figure 3: reproduces" in shown.data and "This build's own seeds: inconclusive. 4 of 5" in shown.data
    assert "Over seeds 0-9 under AVX2 kernels: reproduces; U-maze 18 of 20 seeds" in shown.data
    row = next(r for r in scoreboard.table("book").splitlines() if r.startswith("| Figure 3 |"))
    assert "**yes**" in row
    text = scoreboard.details("book")
    assert "`abcdef0`" in text and scoreboard.COMPUTED in text
    shown = scoreboard.record("fig9", "inconclusive", "one seed", budget="book", study="fig9")  # no study file
    assert "Figure 9: inconclusive" in shown.data
