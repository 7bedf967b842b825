"""``python -m uav_fuzzy_nav.fis``: inspect the two fuzzy controllers from the command line.

  export {oaflc|ptflc} --format fll   print the system in fuzzylite's FLL language
  eval {oaflc|ptflc}                  CSV on stdin (header = input names) -> CSV on stdout
  surface {oaflc|ptflc} --out F.png   draw both control surfaces (paper Figs. 12 and 16)

A system is a name in config/fuzzy (oaflc, ptflc) or a path to a YAML definition.
Exit codes: 0 success, 2 bad input (message on stderr names what is wrong).
"""
from __future__ import annotations

import argparse
import csv
import io
import math
import sys

import numpy as np

from .configio import ConfigError
from .fuzzy import FuzzySystem, load_definition
from .fuzzy.fll import to_fll


class InputError(ValueError):
    """Bad CSV input for ``eval``."""


def evaluate_csv(system: FuzzySystem, text: str) -> str:
    """Evaluate every CSV row; the header must name exactly the system's inputs (any order)."""
    rows = list(csv.reader(io.StringIO(text)))
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows:
        raise InputError("empty input: expected a CSV header naming the inputs " + ",".join(system.input_names))
    header = [h.strip() for h in rows[0]]
    unknown = [h for h in header if h not in system.input_names]
    if unknown:
        raise InputError(f"unknown column {unknown[0]!r}; the inputs of {system.definition.name} are "
                         + ", ".join(system.input_names))
    missing = [n for n in system.input_names if n not in header]
    if missing:
        raise InputError(f"missing column {missing[0]!r}")
    if len(set(header)) != len(header):
        raise InputError("duplicate column in header")
    values = {h: [] for h in header}
    for lineno, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise InputError(f"line {lineno}: expected {len(header)} values, got {len(row)}")
        for h, cell in zip(header, row):
            try:
                x = float(cell)
            except ValueError:
                raise InputError(f"line {lineno}, column {h}: not a number: {cell.strip()!r}") from None
            if not math.isfinite(x):
                raise InputError(f"line {lineno}, column {h}: not finite: {cell.strip()!r}")
            lo, hi = system.definition.variable(h).universe
            if not lo <= x <= hi:
                raise InputError(f"line {lineno}, column {h}: {x:g} is outside the universe [{lo:g}, {hi:g}]")
            values[h].append(x)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(list(header) + list(system.output_names))
    if values[header[0]]:
        result = system(**{h: np.array(v) for h, v in values.items()})
        for i in range(len(values[header[0]])):
            writer.writerow([repr(values[h][i]) for h in header]
                            + [f"{float(result[o][i]):.9g}" for o in system.output_names])
    return out.getvalue()


def draw_surfaces(system: FuzzySystem, path: str, points: int = 81) -> None:
    """Both output surfaces over the (row input, column input) plane, side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = system.definition
    x_var, y_var = d.variable(d.column_input), d.variable(d.row_input)
    gx, gy = np.meshgrid(np.linspace(*x_var.universe, points), np.linspace(*y_var.universe, points))
    out = system(**{x_var.name: gx, y_var.name: gy})
    fig = plt.figure(figsize=(11, 4.8), dpi=110)
    for i, o in enumerate(d.outputs):
        ax = fig.add_subplot(1, len(d.outputs), i + 1, projection="3d")
        ax.plot_surface(gx, gy, out[o.name], cmap="viridis", linewidth=0, antialiased=True)
        ax.set_xlabel(f"{x_var.name} [deg]" if "theta" in x_var.name else x_var.name)
        ax.set_ylabel(f"{y_var.name} [m]" if y_var.name == "d_o" else f"{y_var.name} [deg]")
        ax.set_zlabel(f"{o.name} [{'m/s' if o.name == 'v' else 'deg/s'}]")
        ax.set_title(f"{d.name.upper()}: {o.name}")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m uav_fuzzy_nav.fis", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p_exp = sub.add_parser("export", help="print the system in another format")
    p_exp.add_argument("system")
    p_exp.add_argument("--format", choices=["fll"], default="fll")
    p_eval = sub.add_parser("eval", help="evaluate CSV rows from stdin")
    p_eval.add_argument("system")
    p_surf = sub.add_parser("surface", help="draw the control surfaces")
    p_surf.add_argument("system")
    p_surf.add_argument("--out", required=True, help="PNG file to write")
    p_surf.add_argument("--points", type=int, default=81, help="grid points per axis (default 81)")
    args = parser.parse_args(argv)
    try:
        if args.command == "export":
            sys.stdout.write(to_fll(load_definition(args.system)))
        elif args.command == "eval":
            sys.stdout.write(evaluate_csv(FuzzySystem.load(args.system), sys.stdin.read()))
        else:
            if args.points < 2:
                raise InputError("--points must be >= 2")
            draw_surfaces(FuzzySystem.load(args.system), args.out, args.points)
    except (ConfigError, InputError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
