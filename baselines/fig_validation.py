"""The validation figure and table (docs/validation.md): every experiment the package holds,
predicted with both parameter sets and measured, through the same PedPy analysis.

    python baselines/fig_validation.py [--seeds 0 1 2] [--sets paper calibrated validated] [--out docs/validation]

``--sets`` computes only those sets and keeps the other sets' records already in ``results.json``.

Writes ``results.json`` (every ``sfm-env validate --json`` record), ``table.md`` (model vs measured,
relative errors, which runs the calibration saw) and ``docs/figures/validation.png`` (speed-density
and flow-density of the corridor series; the bottleneck's flow and time-gap distribution).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from sfm_env.validation import experiments_with_data, validate
from sfm_env.validation.analysis import load_measured, analyse
from sfm_env.validation.experiments import experiment
from sfm_env.validation.parameters import (CALIBRATED, FREE_FLOW_SPEED, PARAMETER_SETS, VALIDATED, fit_runs,
                                           physics_step)
from sfm_env.validation.cli import json_safe

STYLE = {"paper": ("tab:red", "s"), "calibrated": ("tab:blue", "^"), "validated": ("tab:green", "D")}


def run_all(seeds, out: Path, sets=PARAMETER_SETS) -> list[dict]:
    path = out / "results.json"
    kept = [r for r in json.loads(path.read_text())["results"] if r["parameters"] not in sets] if path.exists() else []
    results = []
    for name in experiments_with_data():
        for set_name in sets:
            started = time.perf_counter()
            result = validate(name, set_name, seeds=seeds)  # the set's own step and scene options
            result = {"name": name, "parameters": set_name, **{k: v for k, v in result.items() if k != "name"},
                      "role": "fit" if name in fit_runs(set_name) else "test",
                      "wall_time_total": round(time.perf_counter() - started, 1)}
            results.append(json_safe(result))
            print(json.dumps({k: result[k] for k in ("name", "parameters", "density", "speed", "flow")}), flush=True)
    order = {s: k for k, s in enumerate(PARAMETER_SETS)}
    results = sorted(kept + results, key=lambda r: (r["name"], order.get(r["parameters"], 99)))
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"seeds": list(seeds), "results": results}, indent=1))
    return results


def _pct(value) -> str:
    return "-" if value is None else f"{100 * value:+.0f} %"


def _num(value, digits=2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def table(results: list[dict], seeds) -> str:
    lines = [f"Seeds {list(seeds)} per run (mean; sd in results.json). Paper set: SFMParams() with v_d = "
             f"{FREE_FLOW_SPEED} m/s; calibrated: {CALIBRATED} (fit on {', '.join(fit_runs('calibrated'))}); "
             f"validated: SFMParams.validated() (fit on {', '.join(fit_runs('validated'))}, dt = "
             f"{physics_step('validated')} s"
             + (f", corridor openings with jambs {VALIDATED['opening_depth']} m deep" if "opening_depth" in VALIDATED else "")
             + ").", "",
             "| run | set | role | density model / measured [1/m²] | err | speed model / measured [m/s] | err | "
             "flow model / measured [1/(m s)] | err | clogged |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        m = r["measured"]
        e = r.get("error", {})
        lines.append(f"| {r['name']} | {r['parameters']} | {r['role']} | {_num(r['density'])} / {_num(m['density'])} | "
                     f"{_pct(e.get('density'))} | "
                     f"{_num(r['speed'])} / {_num(m['speed'])} | {_pct(e.get('speed'))} | {_num(r['flow'])} / "
                     f"{_num(m['flow'])} | {_pct(e.get('flow'))} | {r['clogged']} of {len(r['seeds'])} |")
    gaps = [r for r in results if "time_gaps" in r]
    if gaps:
        lines += ["", "Bottleneck 040_c_56_h-: flow through the 0.5 m door and time gaps between passages",
                  "", "| set | flow model / measured [1/s] | gap median model / measured [s] | gap 10-90 % model | "
                  "gap 10-90 % measured |", "|---|---|---|---|---|"]
        for r in gaps:
            g, mg = r["time_gaps"], r["measured"]["time_gaps"]
            lines.append(f"| {r['parameters']} | {_num(r['flow_rate'])} / {_num(r['measured']['flow_rate'])} | "
                         f"{_num(g['median'])} / {_num(mg['median'])} | {_num(g['q10'])}-{_num(g['q90'])} | "
                         f"{_num(mg['q10'])}-{_num(mg['q90'])} |")
    return "\n".join(lines) + "\n"


def figure(results: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(19, 4.4))
    corridor = [r for r in results if r["name"].startswith("uo-")]
    measured = {r["name"]: r["measured"] for r in corridor}
    for name, m in measured.items():
        axes[0].plot(m["density"], m["speed"], "ko", ms=7)
        axes[1].plot(m["density"], m["flow"], "ko", ms=7)
        axes[0].annotate(name[3:], (m["density"], m["speed"]), fontsize=7, xytext=(4, 4), textcoords="offset points")
    for set_name, (colour, marker) in STYLE.items():
        rows = [r for r in corridor if r["parameters"] == set_name]
        for ax, key in ((axes[0], "speed"), (axes[1], "flow")):
            shown = [r for r in rows if r["density"] is not None and r[key] is not None]  # None: nobody in view
            for r in shown:
                m = measured[r["name"]]
                ax.annotate("", xy=(r["density"], r[key]), xytext=(m["density"], m[key]),
                            arrowprops={"arrowstyle": "->", "color": colour, "alpha": 0.5})
            ax.plot([r["density"] for r in shown], [r[key] for r in shown], marker, color=colour, ms=7,
                    label=f"model, {set_name} set", ls="none")
    axes[0].plot([], [], "ko", label="experiment (Jülich uo)")
    axes[0].set(xlabel="Voronoi density [1/m²]", ylabel="mean speed [m/s]", title="corridor: speed-density")
    axes[1].set(xlabel="Voronoi density [1/m²]", ylabel="specific flow [1/(m s)]", title="corridor: flow-density")
    axes[0].legend(fontsize=8)
    bottleneck = [r for r in results if r["name"] == "040_c_56_h-"]
    if bottleneck:
        labels = ["experiment"] + [r["parameters"] for r in bottleneck]
        values = [bottleneck[0]["measured"]["flow_rate"]] + [r["flow_rate"] or 0.0 for r in bottleneck]
        axes[2].bar(labels, values, color=["k"] + [STYLE[r["parameters"]][0] for r in bottleneck])
        axes[2].set(ylabel="flow through the door [1/s]", title="bottleneck 040_c_56_h- (0.5 m)")
        exp = experiment("040_c_56_h-")
        measured_gaps = analyse(load_measured(exp), exp)["gaps"]
        bins = np.linspace(0, 3, 31)
        axes[3].hist(measured_gaps, bins=bins, density=True, histtype="step", color="k", lw=2, label="experiment")
        for r in bottleneck:
            if r["gaps"]:
                axes[3].hist(r["gaps"], bins=bins, density=True, histtype="step", color=STYLE[r["parameters"]][0],
                             lw=1.5, label=f"model, {r['parameters']} set")
        axes[3].set(xlabel="time gap between passages [s]", ylabel="density", title="bottleneck: time gaps")
        axes[3].legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--out", type=Path, default=Path("docs/validation"))
    parser.add_argument("--figure", type=Path, default=Path("docs/figures/validation.png"))
    parser.add_argument("--sets", nargs="+", choices=PARAMETER_SETS, default=list(PARAMETER_SETS))
    parser.add_argument("--replot", action="store_true", help="only redraw from OUT/results.json")
    args = parser.parse_args(argv)
    if args.replot:
        stored = json.loads((args.out / "results.json").read_text())
        results, seeds = stored["results"], stored["seeds"]
    else:
        results, seeds = run_all(args.seeds, args.out, tuple(args.sets)), args.seeds
    (args.out / "table.md").write_text(table(results, seeds))
    figure(results, args.figure)
    print((args.out / "table.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
