"""Argument parsers shared by several commands (scenario, methods, gains, seeds)."""

from __future__ import annotations

import argparse

from dcl_gcs.error_models import ErrorModel, make_error_model
from dcl_gcs.errors import ConfigError
from dcl_gcs.methods import METHODS, parse_methods
from dcl_gcs.scenario import Scenario, make_scenario, parse_emitter
from dcl_gcs.solver import SolverConfig


def parse_seeds(text: str) -> list[int]:
    """`0-9`, `3`, or `1,4,7` (ranges and lists may mix: `0-4,10`)."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            part = part.strip()
            if "-" in part[1:]:
                lo, hi = part.split("-", 1)
                if int(hi) < int(lo):
                    raise ConfigError(f"seed range {part!r} runs backwards")
                seeds.extend(range(int(lo), int(hi) + 1))
            elif part:
                seeds.append(int(part))
    except ValueError:
        raise ConfigError(f"seeds must look like 0-9 or 1,2,3; got {text!r}") from None
    if not seeds:
        raise ConfigError("no seed given")
    return seeds


def add_scenario_options(p: argparse.ArgumentParser, radius_m: float = 0.4) -> None:
    g = p.add_argument_group("scenario")
    g.add_argument(
        "--formation",
        default="lattice",
        help="lattice | random | FILE.csv of x,y rows (default lattice)",
    )
    g.add_argument(
        "--robots", type=int, default=25, help="robot count, the UAV node included (default 25)"
    )
    g.add_argument(
        "--side",
        type=float,
        default=1.0,
        metavar="M",
        help="side of the square area, m (default 1.0)",
    )
    g.add_argument(
        "--radius",
        type=float,
        default=radius_m,
        metavar="M",
        help=f"sensing radius R, m (default {radius_m})",
    )
    g.add_argument(
        "--noise", type=float, default=0.0, metavar="STD", help="range noise std, m (default 0)"
    )
    g.add_argument(
        "--errors",
        default="gaussian",
        metavar="MODEL",
        help="range errors: gaussian (std --noise) | uwb (heavy-tailed NLOS, per-link bias, "
        "dropouts) | empirical:FILE.csv (columns true_m,err_m) (default gaussian)",
    )
    g.add_argument(
        "--uav",
        default="boundary",
        help="the UAV (emitter): none | boundary (paper) | centre | INDEX | X,Y for an extra node",
    )


def add_solver_options(p: argparse.ArgumentParser, iterations: int = 2000) -> None:
    g = p.add_argument_group("solver")
    g.add_argument(
        "--alpha",
        type=float,
        default=0.5,
        help="direct-edge gain, a fraction of a safe step (default 0.5)",
    )
    g.add_argument(
        "--beta", type=float, default=0.5, help="S1-edge gain (default 0.5, as the paper)"
    )
    g.add_argument(
        "--iterations",
        type=int,
        default=iterations,
        help=f"iterations per run (default {iterations})",
    )
    g.add_argument(
        "--order",
        choices=("synchronous", "sequential"),
        default="synchronous",
        help="all robots at once (vectorised), or one after another as Alg. 1 (slow)",
    )


def add_method_option(p: argparse.ArgumentParser, default: str = "all") -> None:
    p.add_argument(
        "--methods",
        default=default,
        help=f"comma list or `all` from: {', '.join(METHODS)} (default {default})",
    )


def scenario_from(args: argparse.Namespace, seed: int) -> Scenario:
    return make_scenario(
        formation=args.formation,
        n_robots=args.robots,
        side_m=args.side,
        radius_m=args.radius,
        noise_std_m=args.noise,
        emitter=parse_emitter(args.uav),
        seed=seed,
        errors=error_model_from(args),
    )


def error_model_from(args: argparse.Namespace) -> ErrorModel | None:
    """The --errors model; None for gaussian (the scenario's own noise_std_m path)."""
    spec = str(getattr(args, "errors", "gaussian") or "gaussian")
    if spec == "gaussian":
        return None
    if spec.startswith("empirical:"):
        from logs.calibration_csv import load_calibration_csv  # `--help` loads no reader

        return make_error_model("empirical", calibration=load_calibration_csv(spec[10:]))
    return make_error_model(spec)


def solver_from(args: argparse.Namespace) -> SolverConfig:
    return SolverConfig(
        alpha=args.alpha, beta=args.beta, iterations=args.iterations, order=args.order
    )


def methods_from(args: argparse.Namespace) -> list[str]:
    return parse_methods(args.methods)
