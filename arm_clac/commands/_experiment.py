"""What the ``case-b`` and ``case-c`` commands share: flags, config resolution, staged run.

Configuration of such a command: the shipped ``experiments/<name>.toml`` (or
``--config FILE``), then ``--set KEY=VALUE`` overrides (dotted keys, TOML values:
``--set variant='"uniform"'`` or simply ``--set variant=uniform``), then ``--duration``.
Everything is validated before the output folder is touched; a bad value is one line on
stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Generic, TypeVar

from arm_clac.config import apply_overrides, load_toml
from arm_clac.errors import ConfigError
from arm_clac.metrics import RunMetrics, format_table
from arm_clac.outputs import check_output_dir, default_run_dir, staged_output
from arm_clac.paths import experiment

C = TypeVar("C")


def add_set_argument(p: argparse.ArgumentParser, example: str) -> None:
    """``--set KEY=VALUE`` (repeatable), read by :func:`~arm_clac.config.parse_assignments`."""
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=f"override one config key, e.g. --set {example} (dotted KEY; VALUE read as "
        "TOML, else as a string; repeatable)",
    )


@dataclass(frozen=True)
class OdeCommand(Generic[C]):
    """The subcommand of one ODE case: ``add_parser``, ``run`` and what ``arm-clac run`` uses.

    Attributes:
        name: Experiment name (``"case_b"``); the subcommand is ``case-b``.
        help: Its line in ``arm-clac --help``.
        description: Its ``--help`` description.
        default_duration: Simulated seconds per run of the shipped config (for ``--help``).
        set_example: The ``--set`` example of ``--help``.
        from_mapping: ``from_mapping(data)``: the validated config of a parsed TOML mapping.
        runner: ``runner(config, folder)``: run the case into a folder, return the metrics.
        describe: ``describe(run, metrics)``: the line printed per run after the table.
    """

    name: str
    help: str
    description: str
    default_duration: float
    set_example: str
    from_mapping: Callable[..., C]
    runner: Callable[[C, Path], dict[str, Any]]
    describe: Callable[[str, Mapping[str, Any]], str]

    def add_parser(self, sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
        """Register the subcommand and its flags (``--config``, ``--set``, ``--out``, ...)."""
        name = self.name
        p = sub.add_parser(name.replace("_", "-"), help=self.help, description=self.description)
        p.add_argument(
            "--config", type=Path, help=f"TOML config (default: experiments/{name}.toml)"
        )
        add_set_argument(p, self.set_example)
        p.add_argument("--out", type=Path, help=f"output folder (default: runs/{name}-<time>)")
        p.add_argument(
            "--duration",
            type=float,
            help=f"simulated seconds per run (default {self.default_duration:g})",
        )
        p.add_argument("--overwrite", action="store_true", help="replace a non-empty --out")
        p.add_argument("--quiet", action="store_true", help="print only the output folder")
        from arm_clac.commands.live import add_live_arguments

        add_live_arguments(p)
        p.set_defaults(func=self.run)

    def resolve_config(
        self,
        config_path: Path | None,
        assignments: Sequence[str] = (),
        duration: float | None = None,
    ) -> C:
        """The validated config from a TOML file (default: the shipped one) and overrides."""
        path = config_path if config_path is not None else experiment(f"{self.name}.toml")
        data = apply_overrides(load_toml(path), assignments)
        if duration is not None:
            data["duration"] = duration
        return in_file(path, self.from_mapping, data)

    def run_config(self, config: C, args: argparse.Namespace) -> int:
        """Run a validated config into a staged ``--out``; print the table and a line a run."""
        from arm_clac.commands.live import check_live, stream_recording

        check_live(args)
        out = args.out if args.out is not None else default_run_dir(self.name)
        check_output_dir(out, args.overwrite)
        start = time.perf_counter()
        with staged_output(out, args.overwrite) as stage:
            metrics = self.runner(config, stage)
        wall = time.perf_counter() - start
        if not args.quiet:
            runs = {run: RunMetrics.from_dict(r) for run, r in metrics["runs"].items()}
            print(format_table(runs))
            for run, r in metrics["runs"].items():
                print(self.describe(run, r))
            print(f"wall time {wall:.1f} s")
        print(f"wrote {out}")
        stream_recording(Path(out) / f"{self.name}.rrd", args)
        return 0

    def run(self, args: argparse.Namespace) -> int:
        """Run the shipped (or given) config with the flags' overrides into ``--out``."""
        return self.run_config(self.resolve_config(args.config, args.set, args.duration), args)


def in_file(path: Path, from_mapping: Callable[..., C], data: Mapping[str, Any]) -> C:
    """``from_mapping(data)``, with a ConfigError prefixed by the file's name."""
    try:
        return from_mapping(data)
    except ConfigError as exc:
        raise ConfigError(f"{path.name}: {exc}") from None


def name_list(flag: str, text: str, what: str) -> list[str]:
    """The names given to a comma-separated flag; refuse a flag that names no ``what``."""
    names = [name.strip() for name in text.split(",") if name.strip()]
    if not names:
        raise ConfigError(f"{flag} must name at least one {what}")
    return names
