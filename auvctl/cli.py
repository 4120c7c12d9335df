"""The ``auvctl`` command line: a thin click layer over the library.

Domain errors (:class:`auvctl.errors.AuvctlError`) and operating-system errors
(``OSError``: disk full, read-only folder, ...) become a one-line message and
exit code 1 here, at the boundary, and nowhere else; no traceback. Every stage
command goes through :func:`auvctl.pipeline.run_stage` (run-folder lock, the
check that the parents were made from the spec given, the inputs record).
"""

from __future__ import annotations

import functools
import shlex
import sys
from pathlib import Path

import click

from . import __version__
from .errors import AuvctlError

CONTEXT = {"help_option_names": ["-h", "--help"], "max_content_width": 100}


def _command_line() -> str:
    """The running command, rebuilt from click's context (recorded in provenance)."""
    ctx = click.get_current_context()
    parts = ["auvctl"] + ctx.command_path.split()[1:]
    for param in ctx.command.params:
        value = ctx.params.get(param.name)
        if value is None or value is False or param.name == "help":
            continue
        if isinstance(param, click.Argument):
            parts.append(shlex.quote(str(value)))
        elif value is True:
            parts.append(param.opts[-1])
        else:
            parts += [param.opts[-1], shlex.quote(str(value))]
    return " ".join(parts)


def domain_errors(fn):
    """Turn AuvctlError into click.ClickException (message, exit 1, no traceback)."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except AuvctlError as exc:
            raise click.ClickException(str(exc)) from None
        except OSError as exc:  # not raised through auvctl.atomic: say which file and why
            where = f"{exc.filename}: " if exc.filename else ""
            raise click.ClickException(f"{where}{exc.strerror or exc}") from None
        except KeyboardInterrupt:
            click.echo("interrupted: no artifact of the running stage was written", err=True)
            sys.exit(130)
    return wrapper


def _progress(msg: str) -> None:
    click.echo(f"  {msg}", err=True)


spec_argument = click.argument("spec", required=False, default="study", metavar="[SPEC]")
out_option = click.option("-o", "--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
                          default=None, help="Output folder (default: runs/<study name>).")


def _out_dir(study, out_dir):
    return Path(out_dir) if out_dir is not None else Path("runs") / study.spec["name"]


@click.group(context_settings=CONTEXT)
@click.version_option(__version__, "-V", "--version", prog_name="auvctl")
def main():
    """Robust attitude control design for autonomous underwater vehicles.

    Pipeline: linearize -> design smc | design mu -> analyze -> simulate -> report.
    SPEC is a study spec (YAML) or the name of a built-in one; the default is the
    built-in study of the NPS AUV II at 3 m/s. Numerical libraries run single-threaded
    (AUVCTL_THREADS=N to change; 0 keeps their defaults).
    """
    from .threads import pin_threads
    try:
        pin_threads()
    except ValueError as exc:
        raise click.ClickException(str(exc)) from None


@main.command(context_settings=CONTEXT)
@spec_argument
@domain_errors
def check(spec):
    """Validate SPEC (and the vehicle it names) without running anything."""
    from .spec import load_study
    study = load_study(spec)
    click.echo(f"{study.path}: valid study '{study.spec['name']}' "
               f"(vehicle {study.vehicle['name']} from {study.vehicle_path}), sha256 {study.sha256[:12]}")


@main.command(context_settings=CONTEXT)
@spec_argument
@out_option
@domain_errors
def linearize(spec, out_dir):
    """Trim, linearise and reduce the vehicle at the operating point of SPEC.

    Writes linearize.yaml (summary, provenance) and linearize.npz (A, B, C, D with
    signal names, the full 12-state model, poles, mode shapes, singular values).
    """
    from .spec import load_study
    from .pipeline import run_stage
    study = load_study(spec)
    path = run_stage("linearize", study, _out_dir(study, out_dir), _command_line(), _progress)
    _print_linearize_summary(path)


def _print_linearize_summary(path):
    from .artifacts import read_artifact
    s = read_artifact(path).summary
    for name, value in s["trim"]["free_inputs"].items():
        click.echo(f"trim {name} = {value:.2f}   (residual {s['trim']['residual_max']:.1e})")
    poles = ", ".join(
        f"{p['re']:.4f}{p['im']:+.4f}j" if abs(p["im"]) > 0 else f"{p['re']:.4f}" for p in s["poles"])
    click.echo(f"poles: {poles}")
    for ch in s["frequency"]["channels"]:
        click.echo(f"{ch['output']:>6}: low-frequency gain {ch['low_frequency_gain']:.3g} at "
                   f"{ch['at_rad_s']:g} rad/s, slope {ch['low_frequency_slope_db_per_decade']:.1f} dB/dec, "
                   f"bandwidth {ch['bandwidth_rad_s']:.3g} rad/s ({ch['bandwidth_definition']})")
    click.echo(f"wrote {path}")


@main.group(context_settings=CONTEXT)
def design():
    """Controller design stages (they read the artifacts of linearize)."""


@design.command("smc", context_settings=CONTEXT)
@spec_argument
@out_option
@domain_errors
def design_smc(spec, out_dir):
    """Sliding mode controller (unit vector law) with a Kalman estimator.

    Writes design_smc.yaml (poles, rho bound, verification) and design_smc.npz.
    """
    from .artifacts import read_artifact
    from .spec import load_study
    from .pipeline import run_stage
    study = load_study(spec)
    path = run_stage("design smc", study, _out_dir(study, out_dir), _command_line(), _progress)
    s = read_artifact(path).summary
    fmt = lambda ps: ", ".join(f"{p[0]:.4g}{p[1]:+.4g}j" if p[1] else f"{p[0]:.4g}" for p in ps)
    click.echo(f"sliding poles: {fmt(s['sliding_poles'])}")
    click.echo("estimator poles: " + ", ".join(
        f"{p['re']:.4g}" + (f"{p['im']:+.4g}j" if p["im"] else "") for p in s["estimator"]["continuous_poles"]))
    click.echo(f"rho = {s['rho']:g}, delta = {s['delta']:g}, Phi eigenvalues {fmt(s['phi_eigenvalues'])}; "
               f"sliding region ||e|| < {s['reaching']['region_radius']:.4g}")
    click.echo(f"wrote {path}")


@design.command("mu", context_settings=CONTEXT)
@spec_argument
@out_option
@domain_errors
def design_mu(spec, out_dir):
    """Mu synthesis by D-K iteration with the study's sensitivity bounds.

    Writes design_mu.yaml (mu upper/lower bound per iteration and final, controller
    order, verification) and design_mu.npz (controller K_A..K_D, mu over frequency, D fits).
    """
    from .artifacts import read_artifact
    from .spec import load_study
    from .pipeline import run_stage
    study = load_study(spec)
    path = run_stage("design mu", study, _out_dir(study, out_dir), _command_line(), _progress)
    s = read_artifact(path).summary
    for it in s["iterations"]:
        click.echo(f"iteration {it['iteration']}: gamma {it['gamma']:.4g}, mu upper bound peak "
                   f"{it['mu_upper_bound_peak']:.4g}, D orders {it['d_orders']}, K order {it['controller_order']}")
    m = s["mu_true_plant"]
    click.echo(f"final (best iteration {s['best_iteration']}): mu upper bound {m['mu_upper_bound_peak']:.4g}, "
               f"lower bound {m['mu_lower_bound_peak']:.4g} at {m['peak_frequency_rad_s']:.3g} rad/s; "
               f"controller order {s['controller_order']}; robust performance "
               f"{'achieved' if s['robust_performance_achieved'] else 'NOT achieved (mu >= 1)'}")
    click.echo(f"wrote {path}")


@main.command(context_settings=CONTEXT)
@spec_argument
@out_option
@domain_errors
def analyze(spec, out_dir):
    """Closed-loop analysis of every designed controller on the linear model.

    Singular values of S_o, T_o, K S_o against the bounds, nominal performance, robust
    stability, robust performance mu (upper and lower bounds), classical and disk margins.
    """
    from .artifacts import read_artifact
    from .spec import load_study
    from .pipeline import run_stage
    study = load_study(spec)
    path = run_stage("analyze", study, _out_dir(study, out_dir), _command_line(), _progress)
    _print_analysis_summary(read_artifact(path).summary)
    click.echo(f"wrote {path}")


def _print_analysis_summary(s):
    for name, c in s["controllers"].items():
        rp = c["robust_performance"]
        rp_txt = (f"RP mu upper bound {rp['mu_upper_bound_peak']:.3g} / lower bound {rp['mu_lower_bound_peak']:.3g}"
                  if rp else "RP not evaluated (unstable loop)")
        click.echo(f"{name}: order {c['order']}, {'stable' if c['closed_loop_stable'] else 'UNSTABLE'}; "
                   f"NP {c['nominal_performance']['value']:.3g}, RS {c['robust_stability']['value']:.3g}, {rp_txt}")
        for m in c["loop_margins"]:
            gm = f"{m['gain_margin_db']:.1f} dB" if m["gain_margin_db"] is not None else "inf"
            click.echo(f"   {m['output']:>5}: GM {gm}, PM {m['phase_margin_deg']:.1f} deg, disk margin "
                       f"{m['disk_margin']:.3g} (gain x[{m['disk_gain_range'][0]:.2f}, {m['disk_gain_range'][1]:.2f}], "
                       f"phase +/-{m['disk_phase_margin_deg']:.1f} deg)")
        md = c["multivariable_disk_margin"]
        click.echo(f"   all outputs at once: disk margin >= {md['alpha_guaranteed_from_mu_upper_bound']:.3g} "
                   f"(mu upper bound), <= {md['alpha_destabilising_from_mu_lower_bound']:.3g} (mu lower bound)")


@main.command(context_settings=CONTEXT)
@click.argument("artifact", type=click.Path(path_type=Path))
@domain_errors
def show(artifact):
    """Print an artifact's summary and its provenance chain (verified)."""
    import yaml
    from .artifacts import provenance_chain, read_artifact
    art = read_artifact(artifact)
    prov = art.provenance
    click.echo(f"{art.path}: {prov['kind']} (schema {prov['schema_version']}), created {prov['created']}")
    click.echo(f"  command: {prov['command']}")
    if prov.get("spec"):
        click.echo(f"  spec: {prov['spec']['path']} sha256 {prov['spec']['sha256'][:16]}")
    click.echo(f"  auvctl {prov['tool']['auvctl']} (git {prov['tool']['git_commit'] or 'n/a'}); " +
               ", ".join(f"{k} {v}" for k, v in prov["libraries"].items()))
    click.echo("summary:")
    click.echo("  " + yaml.safe_dump(art.summary, sort_keys=False, width=100).replace("\n", "\n  ").rstrip())
    click.echo("provenance chain (all hashes verified):")
    for node in provenance_chain(artifact):
        click.echo(f"  {'  ' * node['depth']}{node['kind']}: {node['path']} sha256 {node['sha256'][:16]} "
                   f"({node['created']})")


@main.command(context_settings=CONTEXT)
@spec_argument
@out_option
@click.option("--force", is_flag=True, help="Rerun every stage, even those that are up to date.")
@domain_errors
def run(spec, out_dir, force):
    """Run the whole pipeline on SPEC: linearize, design smc, design mu, analyze, simulate, report.

    Stages whose inputs (spec sections, vehicle, parent artifacts, auvctl version) are
    unchanged are skipped; the log says why each stage ran or was skipped.
    """
    import time as _time

    from .artifacts import read_artifact
    from .pipeline import run_pipeline
    from .spec import load_study
    study = load_study(spec)
    out = _out_dir(study, out_dir)
    t0 = _time.perf_counter()
    outcomes = run_pipeline(study, out, force=force, command=_command_line(),
                            log=lambda m: click.echo(m, err=True), progress=_progress)
    total = _time.perf_counter() - t0
    by = {o.name: o for o in outcomes}
    click.echo(f"pipeline finished in {total:.1f} s ({sum(o.ran for o in outcomes)} of {len(outcomes)} "
               f"stages ran); artifacts in {out}")
    lin = read_artifact(by["linearize"].manifest).summary
    for name, value in lin["trim"]["free_inputs"].items():
        click.echo(f"  trim {name} = {value:.2f}; open-loop poles: " + ", ".join(
            f"{p['re']:.3g}{p['im']:+.3g}j" if p["im"] else f"{p['re']:.3g}" for p in lin["poles"]))
    if "design mu" in by:
        mu = read_artifact(by["design mu"].manifest).summary
        m = mu["mu_true_plant"]
        click.echo(f"  mu controller: order {mu['controller_order']}, mu upper bound {m['mu_upper_bound_peak']:.3g}, "
                   f"lower bound {m['mu_lower_bound_peak']:.3g}")
    if "simulate" in by:
        _print_simulation_summary(read_artifact(by["simulate"].manifest).summary)
    if "compare" in by:
        for c in read_artifact(by["compare"].manifest).summary["conclusions"]:
            click.echo(f"  {c['headline']}")
    if "report" in by:
        click.echo(f"report: {by['report'].manifest.with_suffix('.html')}")


@main.command(context_settings=CONTEXT)
@spec_argument
@out_option
@click.option("-c", "--controller", "controllers", multiple=True, type=click.Choice(["smc", "mu"]),
              help="Simulate only these controllers (default: simulate.controllers of the spec).")
@domain_errors
def simulate(spec, out_dir, controllers):
    """Run every scenario with every controller on the nonlinear vehicle, and the range search.

    Writes simulate.yaml (metrics per case, controller and channel; working ranges)
    and simulate.npz (time series).
    """
    from .artifacts import read_artifact
    from .spec import load_study
    from .pipeline import run_stage
    study = load_study(spec)
    path = run_stage("simulate", study, _out_dir(study, out_dir), _command_line(), _progress,
                     controllers=list(controllers) or None)
    _print_simulation_summary(read_artifact(path).summary)
    click.echo(f"wrote {path}")


def _print_simulation_summary(s):
    from .simulation.metrics import channel_summary, saturation_rows
    click.echo(f"{'case':<5}{'ctrl':<5}{'status':<10}" + "".join(f"{'IAE ' + ch:>11}" for ch in ("phi", "theta", "psi"))
               + f"{'IAE sum':>9}{'lin':>8}{'overshoot':>11}{'lin':>8}{'angle lim':>11}{'rate lim':>10}")
    sat = {(r.case, r.controller): r for r in saturation_rows(s)}
    for case, per in s["cases"].items():
        for ctrl, m in per.items():
            row = f"{case:<5}{ctrl:<5}{m['status']:<10}"
            for ch in ("phi", "theta", "psi"):
                row += f"{m['channels'][ch]['iae']:>11.4f}"
            nl = channel_summary(m)
            li = channel_summary(m["linear"]) if "linear" in m else None
            row += f"{nl['iae_sum']:>9.4f}" + (f"{li['iae_sum']:>8.4f}" if li else f"{'-':>8}")
            row += f"{nl['overshoot_max_pct']:>10.1f}%" + (f"{li['overshoot_max_pct']:>7.1f}%" if li else f"{'-':>8}")
            r = sat[(case, ctrl)]
            click.echo(row + f"{r.angle_limit_pct:>10.1f}%{r.rate_limit_pct:>9.1f}%")
    click.echo("(lin: the linear prediction, same controller on the linear model without fin limits; "
               "overshoot: max over the channels; angle/rate lim: time with any fin within "
               f"{100 * s['settings'].get('fin_limit_tolerance', 0.01):g} % of its limit)")
    rs = s.get("range_search")
    if rs:
        for ctrl, r in rs["results"].items():
            lo, hi = r["largest_passing_amplitude_rad"], r["smallest_failing_amplitude_rad"]
            click.echo(f"working range ({ctrl}): tracks {lo if lo is not None else 'nothing'} rad"
                       + (f", fails at {hi:.3g} rad" if hi is not None else " (the maximum tried)"))


@main.command(context_settings=CONTEXT)
@spec_argument
@out_option
@domain_errors
def compare(spec, out_dir):
    """Compare the SMC and mu designs and check the study's conclusions (one rule for every row).

    Reads both designs and, when present, the analysis and the simulations; writes
    compare.yaml (rule, rows, verdicts with their rules and evidence, headlines).
    """
    from .artifacts import read_artifact
    from .pipeline import run_stage
    from .spec import load_study
    study = load_study(spec)
    path = run_stage("compare", study, _out_dir(study, out_dir), _command_line(), _progress)
    for c in read_artifact(path).summary["conclusions"]:
        click.echo(c["headline"])
    click.echo(f"wrote {path}")


@main.command(context_settings=CONTEXT)
@spec_argument
@out_option
@domain_errors
def report(spec, out_dir):
    """Render the HTML report of the run folder of SPEC (one self-contained file).

    Every artifact in the folder that a report section needs is verified first; a
    section whose artifacts are absent is left out. Writes report.html and its
    manifest report.yaml (parents: the artifacts used).
    """
    from .artifacts import read_artifact
    from .spec import load_study
    from .pipeline import run_stage
    study = load_study(spec)
    path = run_stage("report", study, _out_dir(study, out_dir), _command_line(), _progress)
    s = read_artifact(path).summary
    click.echo(f"sections: {', '.join(s['sections'])}")
    if s["stages_missing"]:
        click.echo(f"not in this run folder: {', '.join(s['stages_missing'])}")
    click.echo(f"wrote {path.parent / s['html']}")


@main.command(context_settings=CONTEXT)
@spec_argument
@out_option
@click.option("-n", "--samples", type=click.IntRange(min=1), default=None,
              help="Number of samples (default: campaign.samples of the spec).")
@click.option("-j", "--workers", type=click.IntRange(min=1), default=None,
              help="Local worker processes (default: all cores).")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Run on an existing Dask distributed cluster, e.g. tcp://host:8786.")
@domain_errors
def campaign(spec, out_dir, samples, workers, scheduler):
    """Monte Carlo robustness campaign over the spec's uncertain parameters.

    Deterministic (each sample's random streams derive from the campaign seed and its
    index) and resumable (finished chunks are kept). Needs the design artifacts
    (auvctl run first).
    """
    from .artifacts import read_artifact
    from .spec import load_study
    from .pipeline import run_stage
    study = load_study(spec)
    path = run_stage("campaign", study, _out_dir(study, out_dir), _command_line(), _progress, workers=workers,
                     scheduler=scheduler, samples=samples)
    s = read_artifact(path).summary
    for sc, per in s["results"].items():
        for ctrl, r in per.items():
            lo, hi = r["success_rate_ci95"]
            click.echo(f"case {sc}, {ctrl}: success {r['success_rate']:.1%} (95 % CI {lo:.1%}-{hi:.1%}), "
                       f"{r['diverged']} diverged; IAE sum p50 {r['percentiles']['iae_sum']['p50']:.3g}, "
                       f"p95 {r['percentiles']['iae_sum']['p95']:.3g}")
    tp = s["throughput_simulations_per_minute"]
    click.echo(f"{s['simulations']} simulations in {s['wall_time_s']:.1f} s ({tp:.0f} per minute) on {s['executed_on']}")
    click.echo(f"wrote {path}")


@main.command("spec-reference", context_settings=CONTEXT)
def spec_reference():
    """Print every spec key with its expected value, unit and meaning (Markdown)."""
    from .spec import STUDY_SCHEMA, VEHICLE_SCHEMA
    from .schema import describe
    for title, node in (("Study spec", STUDY_SCHEMA), ("Vehicle spec", VEHICLE_SCHEMA)):
        click.echo(f"## {title}\n\n| key | expected | unit | meaning |\n|---|---|---|---|")
        for row in describe(node):
            key, expected, unit, doc = (c.replace("|", "\\|") for c in row)
            click.echo(f"| `{key}` | {expected} | {unit} | {doc} |")
        click.echo("")


if __name__ == "__main__":  # pragma: no cover
    main()
