"""``report.md`` and the plots from ``montecarlo.json``'s report."""
from __future__ import annotations

from pathlib import Path

import numpy as np


from .. import encounters as enc
from ..alert_performance import report_lines as alerting_lines


def _fmt(v, pct=False):
    if isinstance(v, float):
        if not np.isfinite(v):
            return "n/a"
        return f"{v:.3f}" if not pct else f"{v:.1f}"
    return str(v)


def write_report(out: Path, report: dict, plots: bool) -> None:
    lines = [f"# Monte Carlo safety report\n", f"Encounters: {report['encounters']} (seed {report['seed']}, "
             f"source {report['source']}); NMAC below {report['nmac_m']} m; LOS below r_a; loss of well clear (LoWC) below the "
             f"profile's d_m (eq. 10, a horizontal distance: a cylinder, no time term); sensor faults: "
             f"{report['faults']}.\n", "Resolvable: some manoeuvre of a simple family (straight, or turns at 1/2 "
             "and full rate for 1-8 s or to the end, at v_min or v_max) started when the intruder first enters "
             "the field of regard and range keeps it at or above the NMAC distance (`classification.classify`).\n"]
    if report.get("manoeuvring_intruders"):
        lines.append("Every intruder flies one manoeuvre near its CPA (a turn of up to 90 deg or a speed change, "
                     "`encounters.draw_manoeuvres`): the miss distance and CPA time above are those of its initial "
                     "straight line; separation, losses and resolvability are from its true track.\n")
    if report.get("weighted"):
        ess = {p: next(iter(rows.values()))["effective_encounters"] for p, rows in report["results"].items()}
        lines.append("Importance-weighted: the set carries a weight per encounter (true over sampling density), and "
                     "every rate, ratio and interval below is weighted (sum(w x) / sum(w); intervals resample "
                     "encounters with their weights); counts, minima and medians are of the encounters flown. "
                     "Effective number of encounters (Kish): "
                     + ", ".join(f"{e:.0f} (`{p}`)" for p, e in ess.items()) + ".\n")
    if report.get("cluster"):
        c = report["cluster"]
        lines.append(f"Flown on the Dask cluster at {c['scheduler']}: {c['tasks']} tasks, {c['tasks_rerun']} of them run "
                     f"again ({c['reruns']} reruns; {c['workers_removed']} worker{'s' if c['workers_removed'] != 1 else ''} left during the run), as the "
                     "scheduler counted them.\n")
    for prof, rows in report["results"].items():
        c = report["classification"][prof]
        lines.append(f"\n## Profile `{prof}`\n\nResolvable encounters: {c['resolvable']} of {report['encounters']}; "
                     f"never seen before the CPA: {c['never_seen']}.\n")
        lines.append("| controller | p_los | p_nmac | risk ratio (95 % CI) | risk ratio, resolvable | LoWC ratio (95 % CI) | induced LOS | "
                     "NMAC resolvable / unresolvable | alert rate, no conflict | path overhead % | rejoined route (of alerted), "
                     "median s | min sep m |")
        lines.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for name, m in rows.items():
            rr = (f"{_fmt(m['risk_ratio'])} ({_fmt(m['risk_ratio_ci95'][0])}-{_fmt(m['risk_ratio_ci95'][1])})"
                  if "risk_ratio" in m else "—")
            rrr = _fmt(m["risk_ratio_resolvable"]) if "risk_ratio_resolvable" in m else "—"
            lw = (f"{_fmt(m['lowc_ratio'])} ({_fmt(m['lowc_ratio_ci95'][0])}-{_fmt(m['lowc_ratio_ci95'][1])})"
                  if "lowc_ratio" in m else "—")
            lines.append(f"| {name} | {m['p_los']:.3f} | {m['p_nmac']:.4f} | {rr} | {rrr} | {lw} | {m.get('induced_los', '—')} | "
                         f"{m['nmac_resolvable']} / {m['nmac_unresolvable']} | {_fmt(m['alert_rate_no_conflict'])} | "
                         f"{_fmt(m['path_overhead_pct'], True)} | {m.get('alerted', 0) - m['never_rejoined']} of {m.get('alerted', '?')}, "
                         f"{_fmt(m['rejoin_median_s'], True)} | "
                         f"{m['min_separation_m']:.2f} |")
        lines.append("\np_los / p_nmac by encounter class:\n")
        classes = [k for k in enc.CLASSES if any(k in m["by_class"] for m in rows.values())]
        lines.append("| controller | " + " | ".join(classes) + " | intruder slower | intruder faster |")
        lines.append("|---|" + "---|" * (len(classes) + 2))
        for name, m in rows.items():
            cells = [f"{m['by_class'][k]['p_los']:.3f} / {m['by_class'][k]['p_nmac']:.3f}" for k in classes]
            cells += [f"{m['by_speed_ratio'][k]['p_los']:.3f} / {m['by_speed_ratio'][k]['p_nmac']:.3f}"
                      if k in m["by_speed_ratio"] else "—" for k in ("intruder slower", "intruder faster")]
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        if report.get("alerting", {}).get(prof):
            lines += alerting_lines(report["alerting"][prof])
        if plots:
            lines.append(f"\n![min separation]({prof}_min_separation.png) ![by angle]({prof}_los_by_angle.png)\n")
        if report.get("equipped", {}).get(prof):
            lines += _equipped_lines(report["equipped"][prof], report["encounters"])
    if report.get("sweeps"):
        lines.append("\n## Sensor faults\n")
        for key, sweep in report["sweeps"].items():
            lines.append(f"\n{sweep['what']} (profile `{sweep['profile']}`, first {sweep['encounters']} encounters):\n")
            lines.append("| controller | " + " | ".join(str(lv) for lv in sweep["levels"]) + " |")
            lines.append("|---|" + "---|" * len(sweep["levels"]))
            for name, vals in sweep["p_los"].items():
                lines.append(f"| {name} p_los | " + " | ".join(f"{v:.3f}" for v in vals) + " |")
            for name, vals in sweep["p_nmac"].items():
                lines.append(f"| {name} p_nmac | " + " | ".join(f"{v:.4f}" for v in vals) + " |")
    lines.append(f"\nWall time: {report['wall_time_s']:.0f} s on {report['workers']} worker(s).\n")
    (out / "report.md").write_text("\n".join(lines) + "\n")


def _equipped_lines(eq: dict, total: int) -> list[str]:
    """The report's "Equipped intruders" table of one profile."""
    which = "every encounter" if eq["encounters"] == total else f"the first {eq['encounters']} of the {total} encounters"
    lines = [f"\n### Equipped intruders\n\nOn {which}: `C vs X` is own-ship controller C against intruders flying "
             f"controller X (their own speed and course; `encounters.intruder_vehicle`, `intruder_stack`), `C vs "
             f"unequipped` the same encounters with straight-line intruders. Risk ratio and induced LOS against "
             f"`none vs unequipped`. Intruder alerted: its mode left CRUISE; manoeuvred: its true position got >= "
             f"{eq['manoeuvre_m']} m off its straight line. Equipped rows: {eq['wall_time_s']:.0f} s wall time.\n",
             "| own vs intruder | p_los | p_nmac | risk ratio (95 % CI) | induced LOS | NMAC resolvable / unresolvable "
             "| own alert rate | intruder alerted | intruder manoeuvred | intruder max deviation m, median "
             "| min sep m (min / median) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, m in eq["rows"].items():
        rr = (f"{_fmt(m['risk_ratio'])} ({_fmt(m['risk_ratio_ci95'][0])}-{_fmt(m['risk_ratio_ci95'][1])})"
              if "risk_ratio" in m else "—")
        side = ((_fmt(m["intruder_alert_rate"]), _fmt(m["intruder_manoeuvre_rate"]),
                 f"{m['intruder_max_deviation_median_m']:.2f}") if "intruder_alert_rate" in m else ("—", "—", "—"))
        lines.append(f"| {name} | {m['p_los']:.3f} | {m['p_nmac']:.4f} | {rr} | {m.get('induced_los', '—')} | "
                     f"{m['nmac_resolvable']} / {m['nmac_unresolvable']} | {_fmt(m['alert_rate'])} | "
                     + " | ".join(side) + f" | {m['min_separation_m']:.2f} / {m['median_min_separation_m']:.2f} |")
    return lines


def plot(out: Path, prof: str, raw: dict, angles: dict, r_a: float, nmac_m: float) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 4.5))
    bins = np.linspace(0, 10, 51)
    for name, res in raw.items():
        ax.hist(np.clip(res["min_sep_m"], 0, 10), bins=bins, histtype="step", label=name)
    ax.axvline(r_a, color="k", ls="--", lw=1, label="r_a")
    ax.axvline(nmac_m, color="r", ls=":", lw=1, label="NMAC")
    ax.set(xlabel="minimum separation (m)", ylabel="encounters", title=f"minimum separation, profile {prof}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / f"{prof}_min_separation.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for name, a in angles.items():
        ax.plot(range(len(a)), list(a.values()), marker="o", label=name)
    ax.set_xticks(range(len(a)), list(a), rotation=45, fontsize=7)
    ax.set(xlabel="encounter angle (deg, intruder course relative to own)", ylabel="p_los",
           title=f"loss of separation by encounter angle, profile {prof}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / f"{prof}_los_by_angle.png", dpi=110)
    plt.close(fig)
