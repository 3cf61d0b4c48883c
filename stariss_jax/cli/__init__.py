"""The ``stariss-jax`` command line: run, params, sweep, sensitivity, cases, verify, modes."""

from __future__ import annotations

import argparse
import json
import sys


def _cmd_verify(args) -> int:
    from stariss_jax.verify import run_cases

    rows = run_cases(args.ids)
    header = f"{'id':<22} {'quantity':<48} {'ours':>14} {'reference':>14} {'rel_err':>10} {'tol':>8}  pass"
    print(header)
    print("-" * len(header))
    for r in rows:
        print(
            f"{r.id:<22} {r.quantity[:48]:<48} {r.ours:>14.6g} {r.reference:>14.6g} "
            f"{r.rel_err:>10.2e} {r.tol:>8.1e}  {'yes' if r.passed else 'NO'}"
        )
    n_fail = sum(not r.passed for r in rows)
    print(f"{len(rows) - n_fail} passed, {n_fail} failed")
    if args.json:
        from stariss_jax.outputs import write_json_atomic

        write_json_atomic(args.json, [r.as_dict() for r in rows])
    return 0 if n_fail == 0 else 1


def _cmd_modes(args) -> int:
    from stariss_jax.cli.modes import main as modes_main

    return modes_main(args)


def build_parser() -> argparse.ArgumentParser:
    from stariss_jax._version import __version__

    parser = argparse.ArgumentParser(prog="stariss-jax", description=__doc__)
    parser.add_argument("--version", action="version", version=f"stariss-jax {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    from stariss_jax.cli import sim as cli_sim

    cli_sim.add_subcommands(sub)

    p = sub.add_parser("verify", help="run verification cases against the report and independent references")
    p.add_argument("ids", nargs="*", help="case ids (all by default)")
    p.add_argument("--json", default=None, help="write the rows as JSON to this file")
    p.set_defaults(func=_cmd_verify)

    p = sub.add_parser("modes", help="modal analysis of a structure TOML file")
    p.add_argument("structure", help="structure TOML file")
    p.add_argument("--spin-rpm", type=float, nargs="*", default=[0.0], help="spin rates [rpm]")
    p.add_argument("--out", default="stariss-modes", help="output folder")
    p.set_defaults(func=_cmd_modes)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from stariss_jax import compilation_cache

    compilation_cache.enable()  # on by default; STARISS_JAX_CACHE moves or disables it
    try:
        return int(args.func(args) or 0)
    except (ValueError, KeyError, FileNotFoundError) as exc:
        print(f"stariss-jax: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
