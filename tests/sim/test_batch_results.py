"""Aggregation and compare (sim/batch/results.py) against values worked out by hand (and checked
against published tables: t quantiles, Wilson's and Newcombe's worked examples), and the
benchmark summary-line parser. No Ray, no physics."""
import math

import pytest

from sim.batch.results import aggregate, compare, mean_ci, newcombe, rate_ci, summarize, t_quantile, welch, wilson
from sim.batch.tasks import probe_task, summary_metrics


def test_t_quantiles_match_the_tables():
    assert t_quantile(0.975, 1) == pytest.approx(12.7062047, abs=1e-6)
    assert t_quantile(0.975, 4) == pytest.approx(2.7764451, abs=1e-6)
    assert t_quantile(0.975, 10) == pytest.approx(2.2281389, abs=1e-6)
    assert t_quantile(0.975, 30) == pytest.approx(2.0422725, abs=1e-6)
    assert t_quantile(0.025, 10) == pytest.approx(-2.2281389, abs=1e-6)
    assert t_quantile(0.975, 1e6) == pytest.approx(1.959966, abs=1e-5)


def test_mean_interval_by_hand():
    # 2, 4, 4, 4, 5, 5, 7, 9: mean 5, sample variance 32/7, t(0.975, 7) = 2.3646243
    m = mean_ci([2, 4, 4, 4, 5, 5, 7, 9])
    half = 2.3646243 * math.sqrt(32 / 7 / 8)
    assert m["mean"] == pytest.approx(5.0)
    assert m["ci95_low"] == pytest.approx(5 - half, abs=1e-6) and m["ci95_high"] == pytest.approx(5 + half, abs=1e-6)
    assert m["n"] == 8
    one = mean_ci([3.5])
    assert one["mean"] == one["ci95_low"] == one["ci95_high"] == 3.5


def test_wilson_interval_by_hand():
    # 7 of 10: centre (0.7 + z²/20) / (1 + z²/10), half z·sqrt(0.021 + z²/400) / (1 + z²/10)
    z = 1.959963984540054
    centre = (0.7 + z * z / 20) / (1 + z * z / 10)
    half = z * math.sqrt(0.7 * 0.3 / 10 + z * z / 400) / (1 + z * z / 10)
    lo, hi = wilson(7, 10)
    assert (lo, hi) == (pytest.approx(centre - half), pytest.approx(centre + half))
    assert (lo, hi) == (pytest.approx(0.3968, abs=1e-4), pytest.approx(0.8922, abs=1e-4))
    assert wilson(0, 10)[0] == 0.0 and wilson(0, 10)[1] == pytest.approx(0.2775, abs=1e-4)
    r = rate_ci([1, 0, 1, 1, 0, 1, 1, 1, 0, 1])
    assert r["mean"] == 0.7 and r["ci95_low"] == pytest.approx(lo) and r["rate"]


def test_welch_by_hand():
    a, b = [1, 2, 3, 4], [2, 4, 6, 8, 10]
    # var a 5/3, var b 10; se² = 5/12 + 2; ν = se⁴ / ((5/12)²/3 + 2²/4)
    se2 = 5 / 12 + 2
    nu = se2 ** 2 / ((5 / 12) ** 2 / 3 + 1)
    d, lo, hi, got_nu = welch(a, b)
    assert d == pytest.approx(3.5) and got_nu == pytest.approx(nu)
    half = t_quantile(0.975, nu) * math.sqrt(se2)
    assert (lo, hi) == (pytest.approx(3.5 - half), pytest.approx(3.5 + half))
    assert 2.4469 < t_quantile(0.975, nu) < 2.5706  # between t(0.975, 6) = 2.447 and t(0.975, 5) = 2.571


def test_newcombe_matches_his_worked_example():
    # Newcombe (1998), Stat. Med. 17:873, example (a): 56/70 against 48/80: 0.2, CI 0.0524 .. 0.3339
    d, lo, hi = newcombe(48, 80, 56, 70)
    assert d == pytest.approx(0.2) and lo == pytest.approx(0.0524, abs=1e-4) and hi == pytest.approx(0.3339, abs=1e-4)


def _batch(metrics_list, status=None):
    return {"id": "x", "results": [{"task": f"t{i}", "status": (status or {}).get(i, "ok"), "metrics": m}
                                   for i, m in enumerate(metrics_list)]}


def test_compare_verdicts_and_directions():
    a = _batch([{"falls": f, "goals_for": g, "win": w, "odd": o}
                for f, g, w, o in [(3, 0, 0, 1), (4, 1, 0, 2), (5, 0, 0, 1), (4, 1, 1, 2)]])
    b = _batch([{"falls": f, "goals_for": g, "win": w, "odd": o}
                for f, g, w, o in [(0, 1, 1, 5), (1, 0, 0, 6), (0, 1, 1, 5), (1, 0, 1, 6)]])
    rows = {r["metric"]: r for r in compare(a, b)}
    falls = rows["falls"]
    d, lo, hi, _ = welch([3, 4, 5, 4], [0, 1, 0, 1])
    assert falls["diff"] == pytest.approx(-3.5) and falls["ci95_low"] == pytest.approx(lo)
    assert falls["method"] == "welch" and falls["verdict"] == "better"  # fewer falls
    assert rows["odd"]["verdict"] == "higher"                         # no known direction
    assert rows["goals_for"]["verdict"] == "no clear difference"      # 0.5 against 0.5
    assert rows["win"]["method"] == "newcombe" and rows["win"]["diff"] == pytest.approx(0.5)
    assert rows["win"]["verdict"] == "no clear difference"            # 1/4 against 3/4: too few games
    worse = {r["metric"]: r for r in compare(b, a)}
    assert worse["falls"]["verdict"] == "worse" and worse["falls"]["direction"] == "lower is better"


def test_aggregate_counts_only_ok_results_and_summarize():
    results = [{"task": "a", "status": "ok", "metrics": {"win": 1, "falls": 2}},
               {"task": "b", "status": "ok", "metrics": {"win": 0, "falls": 4}},
               {"task": "c", "status": "failed", "metrics": {"win": 1, "falls": 100}}]
    agg = aggregate(results)
    assert agg["falls"]["mean"] == 3.0 and agg["falls"]["n"] == 2
    assert agg["win"]["rate"] and agg["win"]["mean"] == 0.5
    tasks = [probe_task(1), probe_task(2), probe_task(3), probe_task(4)]
    s = summarize(tasks, results, running=1)
    assert (s["total"], s["done"], s["failed"], s["running"]) == (4, 2, 1, 1)
    assert s["win_rate"] == 0.5 and "groups" not in s


def test_summary_line_parser():
    line = "walk fwd=0.213 m/s back=FELL side=0.1 turn=30.5 deg/s falls_random=0 kicks_ok=17/20 push_min=nan N·s"
    assert summary_metrics(line) == {"fwd": 0.213, "side": 0.1, "turn": 30.5, "falls_random": 0.0, "kicks_ok": 0.85}
    assert summary_metrics("batch serial_s=10.5 ray_s=6.1 speedup=1.72,") == \
        {"serial_s": 10.5, "ray_s": 6.1, "speedup": 1.72}


def _render(renderable) -> str:
    from rich.console import Console

    console = Console(record=True, width=200)
    console.print(renderable)
    return console.export_text()


def test_tables_show_brackets_as_text_not_markup():
    from server.cli_batch import failure_line
    from sim.batch.results import compare_table, failures_table, summary_table

    from sim.batch.tasks import Task

    tasks = [Task("bench", "walk", 1, {"params": "configs/walk/default"}, 60.0),
             Task("bench", "walk", 1, {"params": "configs/walk/fast"}, 60.0)]
    results = [{"task": tasks[0].id, "status": "ok", "metrics": {"fwd": 0.2}},
               {"task": tasks[1].id, "status": "failed", "error": "ValueError: bad [bold]x[/bold] [/oops]",
                "attempts": 2, "metrics": {}}]
    data = {"id": "b[1]", "state": "done", "results": results, "summary": summarize(tasks, results)}
    text = _render(summary_table(data))
    assert "walk[default].fwd" in text and "[fast]" not in text.split("walk[default]")[0] and "b[1]" in text
    text = _render(failures_table(data))
    assert "bad [bold]x[/bold] [/oops]" in text
    assert "[/oops]" in _render(failure_line(results[1]))
    assert "m[x]" in _render(compare_table([{**compare(_batch([{"fwd": 1}, {"fwd": 2}]),
                                                          _batch([{"fwd": 1}, {"fwd": 3}]))[0], "metric": "m[x]"}],
                                           "a[/b]", "c"))


def test_eta_from_the_finished_tasks_wall_times():
    from sim.batch.results import eta_s

    assert eta_s([], 5, [], 2) is None                       # nothing finished: nothing to go by
    assert eta_s([100.0], 0, [], 2) == 0.0                   # all done
    # 120 s tasks (far longer than rich's 30 s window): 4 queued + 2 running 20 s and 150 s on 2 workers
    assert eta_s([100.0, 140.0], 4, [20.0, 150.0], 2) == pytest.approx((4 * 120 + 100 + 0) / 2)
    # one task left on a 4-worker cluster: one worker is busy, not four
    assert eta_s([60.0], 0, [10.0], 4) == pytest.approx(50.0)
    assert eta_s([60.0], 3, [], 8) == pytest.approx(60.0)


def test_compare_gives_no_verdict_on_a_single_run_and_the_summary_no_zero_width_interval():
    from sim.batch.results import compare_table, summary_table

    a = _batch([{"falls": 3.0, "win": 1}])                                     # one game
    b = _batch([{"falls": f, "win": w} for f, w in [(0.0, 0), (0.1, 1), (0.2, 0), (0.1, 1)]])
    rows = {r["metric"]: r for r in compare(a, b)}
    assert rows["falls"]["verdict"] == "too few runs" and rows["falls"]["ci95_low"] is None
    assert rows["falls"]["diff"] == pytest.approx(-2.9)
    assert rows["win"]["method"] == "newcombe" and rows["win"]["note"] == "n=1/4"
    text = _render(compare_table(list(rows.values()), "a", "b"))
    assert "too few runs" in text and "n=1/4" in text and "∞" not in text
    results = [{"task": "t0", "status": "ok", "metrics": {"rtf": 0.907}}]
    data = {"id": "one", "state": "done", "results": results, "summary": summarize([probe_task(0)], results)}
    text = _render(summary_table(data))
    assert "n=1, no interval" in text and "0.907 .. 0.907" not in text


def test_bench_batch_a_missed_bar_exits_1_after_the_summary_line(capsys):
    import typer

    from sim.batch.tasks import load_bench

    bench = load_bench("batch")
    with pytest.raises(typer.BadParameter):
        bench.run(bars="strict")  # refused before any game
    line = "batch serial_s=10.0 ray_s=8.0 speedup=1.25"
    assert bench.finish(line, True, "check") == line
    assert bench.finish(line, False, "report") == line
    with pytest.raises(typer.Exit) as ex:
        bench.finish(line, False, "check")
    assert ex.value.exit_code == 1
    assert capsys.readouterr().out.strip().splitlines()[-1].startswith(line)  # the summary is still the last line
    assert bench.QUICK["bars"] == "report"
