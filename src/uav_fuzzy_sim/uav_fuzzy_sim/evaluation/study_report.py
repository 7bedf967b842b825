"""The study's ``study.md`` and its targets, from ``study.json``'s report (``python -m uav_fuzzy_sim.study``)."""
from __future__ import annotations

import math
from pathlib import Path

from .alert_performance import report_lines


def _f(v, digits=3):
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{digits}f}"


def _ci(pair):
    return f"{_f(pair[0])}-{_f(pair[1])}"


def write_report(out: Path, report: dict) -> None:
    L = ["# Study: the cascade's resolution tuned on a training set, scored on unseen test sets\n",
         "Encounter sets (`encounters.generate`; the test sets were never flown during the tuning):\n",
         "| set | role | encounters | seed | own speed m/s | miss m | speed ratio | CPA time s |",
         "|---|---|---|---|---|---|---|---|"]
    for s in report["sets"]:
        L.append(f"| {s['name']} | {s['role']} | {s['n']} | {s['seed']} | {s['own_speed_m_s']} | "
                 f"{s['miss_m'][0]}..{s['miss_m'][1]} | {s['speed_ratio'][0]}..{s['speed_ratio'][1]} | "
                 f"{s['t_cpa_s'][0]}..{s['t_cpa_s'][1]} |")
    src = report.get("source") or {}
    if src.get("commit"):
        L.append(f"\nSource: commit {src['commit'][:12]}{' with uncommitted changes' if src.get('dirty') else ''}.")
    w = report["objective"]
    L.append(f"\nObjective on the training sets: p_los + {w['W_NMAC']} x NMAC rate among resolvable + {w['W_INDUCED']} x "
             f"induced-LOS rate + {w['W_NUISANCE']} x nuisance alert rate. Search: {report['samples']} random points "
             f"(seed {report['search_seed']}) and {report['refine']} refinements. Wall time "
             f"{report['wall_time_s'] / 60:.1f} min.\n")
    for pname, p in report["profiles"].items():
        L.append(f"## Profile `{pname}`\n")
        L.append("Options, cumulative, on the training sets:\n")
        L.append("| option | objective | p_los | p_nmac | NMAC rate, resolvable | induced LOS | nuisance alert rate |")
        L.append("|---|---|---|---|---|---|---|")
        for o in p["tuning"]["options"]:
            L.append(f"| {o['option']} | {_f(o['objective'], 4)} | {_f(o['p_los'])} | {_f(o['p_nmac'])} | "
                     f"{_f(o['nmac_resolvable_rate'], 4)} | {o['induced']} | {_f(o['nuisance'])} |")
        ch = p["tuning"]["chosen"]
        space = report["space"]
        bound = lambda k, v: " (on the search bound)" if k in space and v in space[k] else ""  # noqa: E731
        L.append(f"\nKept: {p['tuning']['best_option']}. Chosen parameters: "
                 + ", ".join(f"`{k}` {v}{bound(k, v)}" for k, v in ch.items()) + ".\n")
        ct = p["tuning"]["chosen_training"]
        L.append(f"On the training sets: objective {_f(ct['objective'], 4)}, p_los {_f(ct['p_los'])}, "
                 f"NMAC rate resolvable {_f(ct['nmac_resolvable_rate'], 4)}, induced {ct['induced']}, "
                 f"nuisance {_f(ct['nuisance'])}.\n")
        for set_name, rows in p["test"].items():
            L.append(f"Test set `{set_name}`:\n")
            L.append("| controller | p_los (95 % CI) | p_nmac | risk ratio (95 % CI) | risk ratio, resolvable (95 % CI) "
                     "| induced LOS | alert rate, no conflict | alert rate | path overhead % |")
            L.append("|---|---|---|---|---|---|---|---|---|")
            for name, r in rows.items():
                rr = f"{_f(r.get('risk_ratio'))} ({_ci(r['risk_ratio_ci95'])})" if "risk_ratio" in r else "—"
                rrr = (f"{_f(r.get('risk_ratio_resolvable'))} ({_ci(r['risk_ratio_resolvable_ci95'])})"
                       if "risk_ratio_resolvable" in r else "—")
                L.append(f"| {name} | {_f(r['p_los'])} ({_ci(r['p_los_ci95'])}) | {_f(r['p_nmac'], 4)} | {rr} | {rrr} | "
                         f"{r.get('induced_los', '—')} | {_f(r['alert_rate_no_conflict'])} | {_f(r['alert_rate'])} | "
                         f"{_f(r['path_overhead_pct'], 1)} |")
            L.append("")
        for set_name, a in p.get("alerting", {}).items():
            L += report_lines(a, f" of test set `{set_name}`")
        if p["scenarios"]:
            L.append("The paper's six scenarios (a check, not used for the choice): min separation m, expected outcomes\n")
            L.append(f"| scenario | `{pname}` | chosen guidance |")
            L.append("|---|---|---|")
        for r in p["scenarios"]:
            cells = [f"{r[k]['min_separation_m']:.2f}, " + ("met" if not r[k]["missed"] else "MISSED: " + "; ".join(r[k]["missed"]))
                     for k in ("base", "chosen")]
            L.append(f"| {r['scenario']} | {cells[0]} | {cells[1]} |")
        L.append("")
        L.append("Targets (fuzzy_manoeuvre against orca on the test sets):\n")
        for t in p["targets"]:
            L.append(f"- {'met' if t['met'] else 'NOT met'}: {t['what']}")
        L.append("")
    (out / "study.md").write_text("\n".join(L) + "\n")


def targets(test: dict) -> list[dict]:
    """Issue 13's targets for fuzzy_manoeuvre against orca on the test sets."""
    out = []
    for set_name in ("test", "test_shaped"):
        if set_name not in test:
            continue
        f, o = test[set_name]["fuzzy_manoeuvre"], test[set_name]["orca"]
        out.append({"what": f"{set_name}: risk ratio over resolvable {_f(f['risk_ratio_resolvable'])} below orca's "
                            f"{_f(o['risk_ratio_resolvable'])}",
                    "met": bool(f["risk_ratio_resolvable"] < o["risk_ratio_resolvable"])})
        out.append({"what": f"{set_name}: p_los {_f(f['p_los'])} below orca's {_f(o['p_los'])}",
                    "met": bool(f["p_los"] < o["p_los"])})
    for set_name, rows in test.items():
        f = rows["fuzzy_manoeuvre"]
        out.append({"what": f"{set_name}: zero induced losses of separation ({f['induced_los']})",
                    "met": f["induced_los"] == 0})
    if "test_nuisance" in test:
        f, o = test["test_nuisance"]["fuzzy_manoeuvre"], test["test_nuisance"]["orca"]
        out.append({"what": f"test_nuisance: nuisance alert rate {_f(f['alert_rate_no_conflict'])} below orca's "
                            f"manoeuvre rate {_f(o['alert_rate_no_conflict'])} in the same encounters",
                    "met": bool(f["alert_rate_no_conflict"] < o["alert_rate_no_conflict"])})
    return out
