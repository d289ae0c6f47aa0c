"""The verdict rules on synthetic result rows: one case per rule that flips it, the ranking's
tie-breaks, and terminal tables of every scenario kind within 100 columns."""

from __future__ import annotations

from typing import Any

import pytest

from edsm_qp.compare.kinds import KINDS
from edsm_qp.compare.methods import methods_for
from edsm_qp.compare.metrics import METRIC
from edsm_qp.report import format_table, method_verdicts, rank_methods, verdict_sections
from edsm_qp.report.rules import RULES, SLACK_REL, failed_rules
from edsm_qp.report.style import fmt, percent
from edsm_qp.report.tables import TERMINAL_WIDTH, bad_keys, summarize, table_columns, table_marks
from edsm_qp.report.verdict import NOISE_FLOOR, recommendation, timing_noise, verdict_cells


def ds_row(method: str = "edsm", scenario: str = "s", seed: int = 0, **kw: Any) -> dict:
    """A DS row that keeps every rule (second-order, limited, filtered)."""
    row = {"kind": "ds", "scenario": scenario, "method": method, "seed": seed, "params": {},
           "status": "ok", "n_traj": 4, "collisions": 0, "collision_free": 1.0,
           "clearance_measure": "distance", "min_clearance": 0.05, "upper_violation": 0.0,
           "limit_violation": 0.9, "converged": 1.0, "final_error": 0.01, "effort": 1.0,
           "path_length": 2.0, "calls": 1000, "t_median_us": 100.0, "t_p99_us": 300.0,
           "solver_failures": 0, "max_slack": 1e-14, "violated_steps": 0}
    row.update(kw)
    return row


def uav_row(method: str = "pn+edsm+qp", scenario: str = "u", **kw: Any) -> dict:
    row = {"kind": "uav", "scenario": scenario, "method": method, "seed": 0, "params": {},
           "status": "ok", "n_traj": 1, "collisions": 0, "collision_free": 1.0,
           "clearance_measure": "distance", "min_clearance": 10.0, "intercepted": True,
           "intercept_time": 20.0, "miss_distance": 0.5, "peak_overload_g": 1.25,
           "limit_violation": 0.5, "effort": 400.0, "calls": 2500, "t_median_us": 20.0,
           "t_p99_us": 50.0, "solver_failures": 0, "max_slack": 0.0}
    row.update(kw)
    return row


# (case, row changes, the rule it breaks, the column marked bad in the per-scenario table)
FLIPS = [
    ("error", {"status": "error: boom"}, "errors", None),
    ("one collision", {"collisions": 1, "collision_free": 0.75, "min_clearance": -0.2},
     "collision", "collisions"),
    ("goal missed once", {"converged": 0.75}, "task", "converged"),
    ("dynamics broken", {"upper_violation": 2e-6}, "dynamics", "upper_violation"),
    ("input limit exceeded", {"limit_violation": 1.0 + 2e-6}, "limit", "limit_violation"),
    ("one QP call violated", {"violated_steps": 1}, "qp", "violated_steps"),
    ("QP solver failure", {"solver_failures": 1}, "qp", "solver_failures"),
]
# the same rows just inside each threshold keep every rule
KEEPS = [
    ("dynamics at round-off", {"upper_violation": 1e-7}),
    ("at the input limit", {"limit_violation": 1.0}),
    ("slack without a violated call", {"max_slack": 0.3}),
    ("collision only inside the integration tolerance", {"min_clearance": -5e-4}),
]


def test_the_base_row_keeps_every_rule() -> None:
    assert failed_rules(ds_row(), "converged") == []
    # the built-in rules, then one per metric declared with a violation threshold
    # (compare.metrics.METRICS: the zero-order hold's entries)
    assert [r.key for r in RULES][:6] == ["errors", "collision", "task", "dynamics", "limit", "qp"]
    assert [r.key for r in RULES][6:] == ["hold_entries"]


@pytest.mark.parametrize(("case", "change", "rule", "column"), FLIPS, ids=[f[0] for f in FLIPS])
def test_each_rule_flips_the_verdict(case: str, change: dict, rule: str,
                                     column: str | None) -> None:
    rows = [ds_row("edsm"), ds_row("cbf-qp", **change)]
    assert failed_rules(rows[1], "converged") == [rule] or rule == "errors"
    v = {x["method"]: x for x in method_verdicts(rows, "ds")}
    assert v["edsm"]["failed"] == {}
    assert list(v["cbf-qp"]["failed"]) == [rule]
    # the broken method ranks below the trusted one, and is not called "trust"
    ranked = [x["method"] for x in rank_methods(list(v.values()))]
    assert ranked == ["edsm", "cbf-qp"]
    rec = recommendation(list(v.values()), "converged")
    assert "**trust**" in rec[0] and "**trust**" not in rec[1]
    # the verdict table marks the verdict and the evidence column of the broken rule
    header, cells = verdict_cells(list(v.values()), "converged")
    row = dict(zip(header, cells[1], strict=True))
    assert row["verdict"][1] == "bad"
    assert any(m == "bad" for h, (_, m) in row.items() if h not in ("method", "verdict"))
    if column is not None:  # the per-scenario table flags the rule in a column it shows
        summary = summarize(rows, table_columns("ds", summarize(rows)))
        cols = table_columns("ds", summary)
        assert column in [c[0] for c in cols]
        assert column in bad_keys(summary[1], "collisions", "converged")
        hdr, cl = table_marks(summary, cols)
        j = 2 + [c[0] for c in cols].index(column)
        assert cl[1][j][1] == "bad" and cl[0][j][1] != "bad"


@pytest.mark.parametrize(("case", "change"), KEEPS, ids=[k[0] for k in KEEPS])
def test_inside_each_threshold_is_trusted(case: str, change: dict) -> None:
    v = method_verdicts([ds_row("edsm", **change)], "ds")[0]
    assert v["failed"] == {}
    assert "**trust**" in recommendation([v], "converged")[0]


def test_uav_slack_is_relative_to_the_acceleration_limit() -> None:
    # a_max = 1.25 g / 0.5 = 2.5 g = 24.5 m/s²: 2.3e-4 m/s² is 1e-5 of it (kept), 0.3 is 1.2e-2
    a_max = 2.5 * 9.80665
    keep = uav_row(max_slack=2.3e-4)
    brk = uav_row("pn+cbf-qp", max_slack=0.3)
    edge = uav_row("pn+cbf-qp", max_slack=1.01 * SLACK_REL * a_max)
    assert failed_rules(keep, "intercepted") == []
    assert failed_rules(brk, "intercepted") == ["qp"]
    assert failed_rules(edge, "intercepted") == ["qp"]
    assert failed_rules(uav_row(max_slack=0.99 * SLACK_REL * a_max), "intercepted") == []
    # and the terminal table shows the slack column that flags it (it is skipped otherwise)
    text = format_table([keep, brk])
    assert "slack" in text and "0.3!" in text
    assert "slack" not in format_table([keep, uav_row("pn+edsm", max_slack=None)])


def test_clearances_of_different_measures_are_not_pooled() -> None:
    rows = [ds_row(scenario="a", min_clearance=0.4),
            ds_row(scenario="b", clearance_measure="h", min_clearance=0.001)]
    v = method_verdicts(rows, "ds")[0]
    assert v["worst"] == {"distance": 0.4, "h": 0.001}
    header, _ = verdict_cells([v], "converged")
    assert "worst distance [state units]" in header and "worst h [-]" in header


def test_rates_and_counts_share_their_population() -> None:
    rows = [ds_row("dsm", scenario=f"s{i}", collisions=int(i == 0),
                   collision_free=0.75 if i == 0 else 1.0, min_clearance=-0.1 if i == 0
                   else 0.1) for i in range(10)]
    rows[0]["n_traj"] = 1
    v = method_verdicts(rows, "ds")[0]
    assert v["trajectories"] == 37 and v["collided"] == 1
    line = recommendation([v], "converged")[0]
    assert "collides in 1 of 37 trajectories (3 %)" in line


def test_ties_break_by_margin_then_speed_outside_the_noise_then_registry() -> None:
    # same margin, speeds within the 10 % noise floor: registry order (edsm before cbf-qp)
    rows = [ds_row("cbf-qp", t_median_us=95.0), ds_row("edsm", t_median_us=100.0)]
    ranked = [v["method"] for v in rank_methods(method_verdicts(rows, "ds"))]
    assert ranked == ["edsm", "cbf-qp"]
    rec = recommendation(method_verdicts(rows, "ds"), "converged")
    assert all("tie within the 10 % timing noise" in r for r in rec)
    # outside the noise the faster one ranks first and is called the fastest
    rows[0]["t_median_us"] = 50.0
    vs = method_verdicts(rows, "ds")
    assert [v["method"] for v in rank_methods(vs)] == ["cbf-qp", "edsm"]
    assert "the fastest trusted call" in recommendation(vs, "converged")[0]
    # a wider margin wins over speed; equal to 3 significant figures is a tie
    rows[1]["min_clearance"] = 0.05004
    assert [v["method"] for v in rank_methods(method_verdicts(rows, "ds"))] == ["cbf-qp", "edsm"]
    rows[1]["min_clearance"] = 0.06
    assert [v["method"] for v in rank_methods(method_verdicts(rows, "ds"))] == ["edsm", "cbf-qp"]


def test_the_first_broken_rule_ranks_before_the_rates() -> None:
    rows = [ds_row("nominal", collisions=3, collision_free=0.25, min_clearance=-1.0),
            ds_row("dsm", collisions=1, collision_free=0.75, min_clearance=-0.01,
                   upper_violation=2.0),
            ds_row("edsm", converged=0.5), ds_row("cbf-qp", violated_steps=5)]
    ranked = [v["method"] for v in rank_methods(method_verdicts(rows, "ds"))]
    # QP (rule 6) before task (rule 3) before collisions; fewer collisions first
    assert ranked == ["cbf-qp", "edsm", "dsm", "nominal"]


def test_timing_noise_is_the_spread_of_repeated_runs() -> None:
    rows = [ds_row("edsm", seed=s, t_median_us=t) for s, t in ((0, 100.0), (1, 130.0))]
    rows += [ds_row("cbf-qp", seed=s, t_median_us=t) for s, t in ((0, 10.0), (1, 13.0))]
    assert timing_noise(rows) == pytest.approx(0.3)
    assert timing_noise([ds_row()]) == NOISE_FLOOR


def test_p99_is_the_pooled_bound_and_the_rules_are_stated() -> None:
    rows = [ds_row(seed=0, t_p99_us=300.0), ds_row(seed=1, t_p99_us=900.0)]
    assert method_verdicts(rows, "ds")[0]["t_p99_us"] == 900.0
    sec = verdict_sections(rows)
    assert "**Trust** means every rule holds in every run" in sec["markdown"]
    assert "1e-06 state units/s" in sec["markdown"] and "Ranking:" in sec["markdown"]
    assert [r["key"] for r in sec["data"]["rules"]] == [r.key for r in RULES]


@pytest.mark.parametrize(("value", "text"), [
    (0.0, "0"), (134.3, "134"), (3884.7, "3880"), (7.5600000000000005, "7.56"),
    (0.0123456, "0.0123"), (2.3e-14, "2.3e-14"), (-0.002, "-0.002"), (24.35, "24.4")])
def test_numbers_have_3_significant_figures(value: float, text: str) -> None:
    assert fmt(value) == text


@pytest.mark.parametrize(("rate", "text"), [
    (0.0, "0 %"), (1.0, "100 %"), (0.375, "38 %"), (0.0056, "0.56 %"), (0.9999, "99.9 %")])
def test_percentages(rate: float, text: str) -> None:
    assert percent(rate) == text


def _wide_rows(kind: str) -> list[dict]:
    """Rows of ``kind`` with every summary column filled with wide values."""
    spec = KINDS[kind]
    rows = []
    for i, m in enumerate(methods_for(kind)):
        for scen in ("a-long-scenario-name-one", "another-long-scenario-name"):
            row: dict[str, Any] = {"kind": kind, "scenario": scen, "method": m.name, "seed": 0,
                                   "params": {}, "status": "ok", "n_traj": 39,
                                   "clearance_measure": "mixed"}
            for key, _, _ in spec.summary_columns + tuple(
                    (k, "", "") for k in ("upper_violation", "limit_violation", "max_slack",
                                          "violated_steps", "solver_failures", "calls")):
                unit = METRIC[key].display
                row[key] = (0.5 if unit == "percent" else -0.0123456 if i % 2 else 12345.6)
            row["collisions"] = i % 2
            rows.append(row)
    return rows


@pytest.mark.parametrize("kind", list(KINDS))
def test_terminal_tables_of_every_kind_fit_100_columns(kind: str) -> None:
    rows = _wide_rows(kind)
    text = verdict_sections(rows)["text"] + "\n" + format_table(rows)
    too_wide = [line for line in text.splitlines() if len(line) > TERMINAL_WIDTH]
    assert not too_wide, too_wide[:3]
    assert "!" in text  # the flags are there


def test_per_scenario_times_within_the_noise_share_the_best_mark() -> None:
    rows = [ds_row("edsm", t_median_us=100.0), ds_row("dsm", t_median_us=105.0),
            ds_row("cbf-qp", t_median_us=200.0)]
    cols = table_columns("ds", summarize(rows))
    summary = summarize(rows, cols)
    _, cells = table_marks(summary, cols)
    j = 2 + [c[0] for c in cols].index("t_median_us")
    assert [row[j][1] for row in cells] == ["best", "best", ""]


def test_a_metric_with_a_threshold_of_its_own_is_a_rule(monkeypatch: pytest.MonkeyPatch) -> None:
    """A metric another module adds with ``violation=`` flags without special code."""
    from edsm_qp.compare.metrics import Metric
    from edsm_qp.report import rules

    m = Metric("zoh_unsafe_steps", "ZOH unsafe steps", "count", "sum", "lower", violation=0.0)
    rule = rules.metric_rule(m)
    assert rule.key == "zoh_unsafe_steps" and rule.evidence == ("zoh_unsafe_steps",)
    assert "ZOH unsafe steps ≤ 0" in rule.statement
    monkeypatch.setattr(rules, "RULES", (*rules.RULES, rule))
    monkeypatch.setitem(rules.RULE, rule.key, rule)
    assert failed_rules(ds_row(zoh_unsafe_steps=0), "converged") == []
    assert failed_rules(ds_row(zoh_unsafe_steps=3), "converged") == ["zoh_unsafe_steps"]
    assert "zoh_unsafe_steps" in bad_keys(ds_row(zoh_unsafe_steps=3), "collisions", "converged")
