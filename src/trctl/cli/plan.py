"""``trctl plan``: predictions and RP-check warnings for a drive sequence (``trctl.analysis.plan``)."""

from __future__ import annotations

import sys
from pathlib import Path

import click

__all__ = ["plan"]

#: Exit status of ``--strict`` when there are warnings (1 is a bad file or input, 2 a usage error).
STRICT_EXIT = 3


@click.command("plan", short_help="Plan a drive sequence and check it as RP-check did.")
@click.argument("sequence_file", metavar="FILE", type=click.Path(dir_okay=False))
@click.option("--speed-ratio", type=float, default=None,
              help="Expected TRCTL speed ratio in (0, 1] [default: 0.85, paper Sec. 4.2].")  # fmt: skip
@click.option("--from", "from_logs", multiple=True, type=click.Path(exists=False),
              help="Drive logs (trctl telemetry files or folders; repeatable): measure the speed ratio, "
                   "traverse rate and Mbit/m there and plan with them.")  # fmt: skip
@click.option("--margin", "timeout_margin", type=float, default=0.2, show_default=True,
              help="Warn when a timeout is less than this fraction above the predicted time.")  # fmt: skip
@click.option("--mbit-per-m", "mbit", nargs=2, type=float, default=None, metavar="TRCTL PLANAR",
              help="Telemetry Mbit/m, TRCTL and planar [default: paper Table 2, 1.2 0.7].")  # fmt: skip
@click.option("--json", "json_out", type=click.Path(dir_okay=False), default=None,
              help="Write the plan as strict JSON ('-': stdout).")  # fmt: skip
@click.option("--strict", is_flag=True, help=f"Exit with status {STRICT_EXIT} on any RP-check warning.")
def plan(sequence_file: str, speed_ratio: float | None, from_logs: tuple[str, ...], timeout_margin: float,
         mbit: tuple[float, float] | None, json_out: str | None, strict: bool) -> None:  # fmt: skip
    """Plan a drive sequence: per step and in total the length, planar and predicted TRCTL durations,
    VO stop time, the controller's drive-step timeout and the telemetry volume; RP-check warnings on
    stderr (one line each, with the step number). FILE is a drive-sequence TOML file or the name of a
    packaged one (``trctl scenarios`` lists the scenarios' sequences)."""
    from ..analysis.plan import PAPER_MBIT_PER_M, PlanInputs, measure_logs, plan_sequence
    from ..control.sequence import load_sequence, write_text_atomic
    from ..io.strict_json import dumps

    if speed_ratio is not None and from_logs:
        raise click.UsageError("give --speed-ratio or --from, not both")
    try:
        seq = load_sequence(sequence_file)
        if from_logs:
            inputs = PlanInputs.from_logs(measure_logs(from_logs), timeout_margin)
        else:
            kw = {} if speed_ratio is None else {"speed_ratio": speed_ratio, "source": "--speed-ratio"}
            inputs = PlanInputs(timeout_margin=timeout_margin, **kw)  # type: ignore[arg-type]
        if mbit is not None:
            m = dict(PAPER_MBIT_PER_M)
            m.update(trctl=mbit[0], planar=mbit[1])
            src = inputs.source + ", --mbit-per-m"
            inputs = PlanInputs(inputs.speed_ratio, m, inputs.timeout_margin, src, inputs.measured)
        p = plan_sequence(seq, inputs)
    except ValueError as e:
        raise click.ClickException(str(e)) from None
    if json_out != "-":
        click.echo(p.format_table())
    for w in p.warnings:
        click.echo(w.line(), err=True)
    if json_out:
        text = dumps(p.to_dict(), indent=1)
        if json_out == "-":
            click.echo(text)
        else:
            try:
                write_text_atomic(Path(json_out), text + "\n")
            except OSError as e:
                raise click.ClickException(f"{json_out}: cannot write ({e.strerror or e})") from None
            click.echo(f"wrote {json_out}")
    if strict and p.warnings:
        click.echo(f"Error: {len(p.warnings)} RP-check warning(s) (--strict)", err=True)
        sys.exit(STRICT_EXIT)
