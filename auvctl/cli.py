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
        value = ctx.params.get(param.name) if param.expose_value else ctx.meta.get(f"auvctl.{param.name}")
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
            raise click.ClickException(str(exc) + _causes(exc)) from None
        except OSError as exc:  # not raised through auvctl.atomic: say which file and why
            where = f"{exc.filename}: " if exc.filename else ""
            raise click.ClickException(f"{where}{exc.strerror or exc}") from None
        except KeyboardInterrupt:
            click.echo("interrupted: no artifact of the running stage was written", err=True)
            sys.exit(130)
    return wrapper


def _progress(msg: str) -> None:
    if _verbosity() >= 0:
        click.echo(f"  {msg}", err=True)


def _log(msg: str) -> None:
    """A line of `auvctl run`'s log (stderr; not with -q)."""
    if _verbosity() >= 0:
        click.echo(msg, err=True)


_ALLOW_EXTERNAL = "auvctl.allow_external_vehicle"


def _remember(ctx, param, value):
    ctx.meta[f"auvctl.{param.name}"] = value
    return value


def spec_argument(fn):
    """SPEC (a study spec path or a built-in name) and --allow-external-vehicle."""
    fn = click.option("--allow-external-vehicle", is_flag=True, expose_value=False, callback=_remember,
                      help="Accept a vehicle spec outside the study's folder and the built-in specs "
                           "(symbolic links are resolved before this check).")(fn)
    return click.argument("spec", required=False, default="study", metavar="[SPEC]")(fn)


def _load(spec):
    """The validated study (every spec error at once), honouring --allow-external-vehicle."""
    from .spec import load_study
    ctx = click.get_current_context()
    return load_study(spec, allow_external_vehicle=bool(ctx.meta.get(_ALLOW_EXTERNAL, False)))


def _run_one(name: str, spec, out_dir, **options):
    """Load SPEC, run the stage ``name`` alone (:func:`auvctl.pipeline.run_stage`); return (manifest path, summary)."""
    from .artifacts import read_artifact
    from .pipeline import run_stage
    study = _load(spec)
    path = run_stage(name, study, _out_dir(study, out_dir), _command_line(), _progress, **options)
    return path, read_artifact(path).summary


def _complex(p, fmt: str) -> str:
    """A pole {'re', 'im'} as text (non-finite parts as nan/inf)."""
    im = p["im"]
    if isinstance(im, (int, float)) and im == 0:
        return _num(p["re"], fmt)
    return f"{_num(p['re'], fmt)}{_num(im, '+' + fmt)}j"


def _num(value, fmt: str = "g") -> str:
    """A summary number formatted with ``fmt``; non-finite ones print as nan, inf or -inf.

    Artifact summaries store NaN and infinities as the strings 'nan', 'inf', '-inf'
    (``artifacts.to_plain``); None prints as n/a.
    """
    if value is None:
        return "n/a"
    try:
        v = float(value)
    except (TypeError, ValueError):
        return str(value)
    if v != v:
        return "nan"
    if v in (float("inf"), float("-inf")):
        return "inf" if v > 0 else "-inf"
    return format(v, fmt)
out_option = click.option("-o", "--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
                          default=None, help="Output folder (default: runs/<study name>).")


def _out_dir(study, out_dir):
    """-o DIR, else runs/<study name>, which must stay inside runs/ (symbolic links resolved)."""
    if out_dir is not None:
        return Path(out_dir)
    from .errors import SpecError
    runs = Path("runs")
    out = runs / study.spec["name"]
    inside = out.resolve()
    if inside == runs.resolve() or not inside.is_relative_to(runs.resolve()):
        raise SpecError(study.path, "name", f"a study name whose output folder stays inside {runs.resolve()} "
                        f"(or pass -o DIR)", f"{study.spec['name']!r}, whose folder {out} resolves to {inside}")
    return out


# ---- daily use (issue 14 item 5): -q/-v, --json, line numbers of spec errors ---------------------------

#: ctx.meta keys: the verbosity (-1 quiet, 0 normal, 1 verbose) and the real stdout under -q
_VERBOSITY, _STDOUT = "auvctl.verbosity", "auvctl.stdout"

json_option = click.option("--json", "as_json", is_flag=True, help="Print the result as JSON (stdout).")


def _verbosity() -> int:
    ctx = click.get_current_context(silent=True)
    return ctx.meta.get(_VERBOSITY, 0) if ctx is not None else 0


class _QuietStdout:
    """Under -q: hold a command's standard output and print only its last line (not after an error)."""

    def __init__(self, real):
        import io
        self.real, self.buffer = real, io.StringIO()

    def __enter__(self):
        sys.stdout = self.buffer
        return self

    def __exit__(self, exc_type, exc, tb):
        sys.stdout = self.real
        lines = [line for line in self.buffer.getvalue().splitlines() if line.strip()]
        if exc_type is None and lines:
            click.echo(lines[-1], file=self.real)
        return None


def _set_verbosity(ctx, level: int) -> None:
    ctx.meta[_VERBOSITY] = level
    ctx.meta[_STDOUT] = sys.stdout
    if level < 0:
        ctx.with_resource(_QuietStdout(sys.stdout))


def _emit_json(obj) -> None:
    """``obj`` as JSON on the real standard output (also under -q); non-finite numbers as null."""
    import json
    import math

    from .artifacts import to_plain

    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {str(k): clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v
    ctx = click.get_current_context(silent=True)
    out = ctx.meta.get(_STDOUT) if ctx is not None else None
    click.echo(json.dumps(clean(to_plain(obj)), indent=2, default=str), file=out or sys.stdout)


def _causes(exc: BaseException) -> str:
    """Under -v: the chain of causes of an error, one line each ('' otherwise)."""
    if _verbosity() <= 0:
        return ""
    out, cause, seen = "", exc.__cause__ or exc.__context__, set()
    while cause is not None and id(cause) not in seen:
        seen.add(id(cause))
        out += f"\n  caused by {type(cause).__name__}: {cause}"
        cause = cause.__cause__ or cause.__context__
    return out


class _LineCache:
    """Line of a key path in a spec file (each file composed once, only when asked)."""

    def __init__(self):
        self.files = {}

    def line(self, path, key):
        from .spec_check import file_key_lines, line_of
        if path not in self.files:
            self.files[path] = file_key_lines(path)
        return line_of(self.files[path], key)


def _located_errors(exc) -> str:
    """The message of a SpecError (or SpecErrors) with FILE:LINE in front of every error that has a line."""
    errors = getattr(exc, "errors", None) or [exc]
    lines = _LineCache()
    texts = []
    for e in errors:
        text = str(e)
        line = lines.line(e.path, e.key) if isinstance(e.key, str) else None
        if line is not None and text.startswith(f"{e.path}: "):
            text = f"{e.path}:{line}: " + text[len(e.path) + 2:]
        texts.append(text)
    if len(texts) == 1:
        return texts[0]
    return f"{len(texts)} errors in the spec:\n" + "\n".join(f"  {x}" for x in texts)


@click.group(context_settings=CONTEXT)
@click.version_option(__version__, "-V", "--version", prog_name="auvctl")
@click.option("-q", "--quiet", is_flag=True, help="Print only errors and the final line of a command.")
@click.option("-v", "--verbose", is_flag=True, help="Print debug detail (every changed key, the cause of an "
                                                    "error, the arrays of every artifact shown).")
@click.pass_context
def main(ctx, quiet, verbose):
    """Robust attitude control design for autonomous underwater vehicles.

    Pipeline: linearize -> design smc | design mu | design lqr -> analyze -> simulate -> compare
    -> variants -> schedule -> report.
    SPEC is a study spec (YAML) or the name of a built-in one; the default is the
    built-in study of the NPS AUV II at 3 m/s. Numerical libraries run single-threaded
    (AUVCTL_THREADS=N to change; 0 keeps their defaults).
    """
    if quiet and verbose:
        raise click.UsageError("-q/--quiet and -v/--verbose exclude each other")
    _set_verbosity(ctx, -1 if quiet else (1 if verbose else 0))
    from .threads import pin_threads
    try:
        pin_threads()
    except ValueError as exc:
        raise click.ClickException(str(exc)) from None


@main.command(context_settings=CONTEXT)
@spec_argument
@click.option("--strict", is_flag=True, help="Fail (exit code 1) on warnings too.")
@domain_errors
def check(spec, strict):
    """Validate SPEC (and the vehicle it names) without running anything.

    Every error at once, each as FILE:LINE: key path: expected, got (an unknown key
    with the closest allowed one), including the cross-field checks the stages would
    make later. Then warnings (stderr) on values that are valid but implausible, e.g.
    an angle in rad that reads as degrees; they fail only with --strict.
    """
    from .errors import SpecError
    from .spec_check import plausibility_warnings
    try:
        study = _load(spec)
    except SpecError as exc:
        raise click.ClickException(_located_errors(exc)) from None
    warnings = plausibility_warnings(study)
    lines = _LineCache()
    for w in warnings if _verbosity() >= 0 else ():
        click.echo(f"warning: {w.text(lines.line(w.path, w.key))}", err=True)
    if warnings and strict:
        raise click.ClickException(f"{study.path}: {len(warnings)} warning(s), and --strict fails on warnings")
    tail = f"; {len(warnings)} warning(s)" if warnings else ""
    if study.variants:
        click.echo(f"variants (each valid with its overrides merged): {', '.join(study.variants)}")
    if study.spec.get("schedule") is not None:
        from .spec import point_studies
        click.echo("schedule points (each valid with its operating point): " + ", ".join(
            f"{p.name} ({p.speed:g} m/s, pitch {p.pitch:g} rad)" for p, _ in point_studies(study)))
    click.echo(f"{study.path}: valid study '{study.spec['name']}' "
               f"(vehicle {study.vehicle['name']} from {study.vehicle_path}), sha256 {study.sha256[:12]}{tail}")


@main.command(context_settings=CONTEXT)
@spec_argument
@out_option
@domain_errors
def linearize(spec, out_dir):
    """Trim, linearise and reduce the vehicle at the operating point of SPEC.

    Writes linearize.yaml (summary, provenance) and linearize.npz (A, B, C, D with
    signal names, the full 12-state model, poles, mode shapes, singular values).
    """
    from .pipeline import run_stage
    study = _load(spec)
    path = run_stage("linearize", study, _out_dir(study, out_dir), _command_line(), _progress)
    _print_linearize_summary(path)


def _print_linearize_summary(path):
    from .artifacts import read_artifact
    s = read_artifact(path).summary
    for name, value in s["trim"]["free_inputs"].items():
        click.echo(f"trim {name} = {_num(value, '.2f')}   (residual {_num(s['trim']['residual_max'], '.1e')})")
    poles = ", ".join(_complex(p, ".4f") for p in s["poles"])
    click.echo(f"poles: {poles}")
    for ch in s["frequency"]["channels"]:
        click.echo(f"{ch['output']:>6}: low-frequency gain {_num(ch['low_frequency_gain'], '.3g')} at "
                   f"{_num(ch['at_rad_s'])} rad/s, slope {_num(ch['low_frequency_slope_db_per_decade'], '.1f')} "
                   f"dB/dec, bandwidth {_num(ch['bandwidth_rad_s'], '.3g')} rad/s ({ch['bandwidth_definition']})")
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
    path, s = _run_one("design smc", spec, out_dir)
    fmt = lambda ps: ", ".join(_complex({"re": p[0], "im": p[1]}, ".4g") for p in ps)
    click.echo(f"sliding poles: {fmt(s['sliding_poles'])}")
    click.echo("estimator poles: " + ", ".join(_complex(p, ".4g") for p in s["estimator"]["continuous_poles"]))
    click.echo(f"rho = {_num(s['rho'])}, delta = {_num(s['delta'])}, Phi eigenvalues {fmt(s['phi_eigenvalues'])}; "
               f"sliding region ||e|| < {_num(s['reaching']['region_radius'], '.4g')}")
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
    path, s = _run_one("design mu", spec, out_dir)
    for it in s["iterations"]:
        click.echo(f"iteration {it['iteration']}: gamma {_num(it['gamma'], '.4g')}, mu upper bound peak "
                   f"{_num(it['mu_upper_bound_peak'], '.4g')}, D orders {it['d_orders']}, "
                   f"K order {it['controller_order']}")
    m = s["mu_true_plant"]
    click.echo(f"final (best iteration {s['best_iteration']}): mu upper bound {_num(m['mu_upper_bound_peak'], '.4g')}, "
               f"lower bound {_num(m['mu_lower_bound_peak'], '.4g')} at {_num(m['peak_frequency_rad_s'], '.3g')} rad/s; "
               f"controller order {s['controller_order']}; robust performance "
               f"{'achieved' if s['robust_performance_achieved'] else 'NOT achieved (mu >= 1)'}")
    click.echo(f"wrote {path}")


@design.command("lqr", context_settings=CONTEXT)
@spec_argument
@out_option
@domain_errors
def design_lqr(spec, out_dir):
    """The classical baseline: LQI state feedback (Bryson weights) with the SMC's Kalman estimator.

    Needs a design_lqr section in SPEC. Writes design_lqr.yaml (weights, poles, verification)
    and design_lqr.npz (gains, continuous controller Kc_A..Kc_D, sampled controller Kd_A..Kd_D).
    """
    path, s = _run_one("design lqr", spec, out_dir)
    click.echo("state-feedback poles: " + ", ".join(_complex(p, ".4g") for p in s["state_feedback_poles"]))
    click.echo("estimator poles: " + ", ".join(_complex(p, ".4g") for p in s["estimator"]["continuous_poles"]))
    v = s["verification"]
    click.echo(f"controller order {s['controller_order']} at {_num(s['sample_time_s'])} s; loop with the estimator "
               f"stable: {v['observer_loop_stable']} (separation mismatch {_num(v['separation_mismatch'], '.2g')}); "
               f"DC gain from a fin disturbance to the attitude {_num(v['input_disturbance_dc_gain_max'], '.2g')}")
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
    path, s = _run_one("analyze", spec, out_dir)
    _print_analysis_summary(s)
    click.echo(f"wrote {path}")


def _print_analysis_summary(s):
    for name, c in s["controllers"].items():
        rp = c["robust_performance"]
        rp_txt = (f"RP mu upper bound {_num(rp['mu_upper_bound_peak'], '.3g')} / lower bound "
                  f"{_num(rp['mu_lower_bound_peak'], '.3g')}" if rp else "RP not evaluated (unstable loop)")
        click.echo(f"{name}: order {c['order']}, {'stable' if c['closed_loop_stable'] else 'UNSTABLE'}; "
                   f"NP {_num(c['nominal_performance']['value'], '.3g')}, "
                   f"RS {_num(c['robust_stability']['value'], '.3g')}, {rp_txt}")
        for m in c["loop_margins"]:
            gm = f"{_num(m['gain_margin_db'], '.1f')} dB" if m["gain_margin_db"] is not None else "inf"
            lo, hi = m["disk_gain_range"]
            click.echo(f"   {m['output']:>5}: GM {gm}, PM {_num(m['phase_margin_deg'], '.1f')} deg, disk margin "
                       f"{_num(m['disk_margin'], '.3g')} (gain x[{_num(lo, '.2f')}, {_num(hi, '.2f')}], "
                       f"phase +/-{_num(m['disk_phase_margin_deg'], '.1f')} deg)")
        md = c["multivariable_disk_margin"]
        click.echo(f"   all outputs at once: disk margin >= {_num(md['alpha_guaranteed_from_mu_upper_bound'], '.3g')} "
                   f"(mu upper bound), <= {_num(md['alpha_destabilising_from_mu_lower_bound'], '.3g')} "
                   f"(mu lower bound)")




def _manifest_problem(path: Path) -> str | None:
    """What makes ``path`` structurally not an artifact manifest (None if it is one); see
    :func:`auvctl.artifacts.manifest_problem`."""
    import yaml
    from .artifacts import MANIFEST_MAX_BYTES, manifest_problem
    try:
        if not path.is_file():
            return "not a file"
        if path.stat().st_size > MANIFEST_MAX_BYTES:
            return f"larger than {MANIFEST_MAX_BYTES >> 20} MiB"
        doc = yaml.safe_load(path.read_bytes().decode("utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError, RecursionError):
        return "not a readable YAML manifest"
    return manifest_problem(doc)


def _check_manifest_tree(path: Path) -> None:
    """ArtifactError (one line) if the manifest or any manifest it descends from is malformed."""
    import yaml
    from .errors import ArtifactError
    todo, seen = [Path(path)], set()
    while todo:
        p = todo.pop()
        key = str(p.resolve())
        if key in seen or not p.exists():
            continue  # a missing parent is reported when the chain is verified
        seen.add(key)
        problem = _manifest_problem(p)
        if problem:
            raise ArtifactError(f"{p}: malformed artifact manifest: {problem}")
        prov = yaml.safe_load(p.read_text(encoding="utf-8"))["provenance"]
        todo += [p.parent / q["path"] for q in prov.get("parents") or []]


def _show_targets(target: Path) -> list[Path]:
    """The manifests ``show`` prints for TARGET: a manifest, an artifact's data file, or a folder."""
    from .errors import ArtifactError
    if target.is_dir():
        found = sorted(p for p in target.glob("*.yaml") if p.is_file() and _manifest_problem(p) is None)
        if not found:
            raise ArtifactError(f"{target}: a folder with no artifact manifest (*.yaml with a provenance record)")
        return found
    if target.suffix in (".yaml", ".yml") or not target.exists():
        return [target]
    manifest = target.with_suffix(".yaml")
    if manifest.is_file() and _manifest_problem(manifest) is not None:
        return [manifest]  # its problem is reported as for the manifest itself
    if manifest.is_file():
        import yaml
        files = yaml.safe_load(manifest.read_text(encoding="utf-8")).get("files") or {}
        if target.name in files or target.suffix == ".html":
            return [manifest]
    raise ArtifactError(f"{target}: not an artifact manifest, and no manifest {manifest.name} beside it lists it")


@main.command(context_settings=CONTEXT)
@click.argument("artifact", type=click.Path(path_type=Path))
@json_option
@domain_errors
def show(artifact, as_json):
    """Print an artifact's summary and its provenance chain (verified).

    ARTIFACT is a manifest (.yaml), a data file of an artifact (.npz: its manifest and
    its arrays; .html: its manifest) or a run folder (every artifact in it). An .npz
    file without a manifest has its arrays listed (nothing to verify).
    """
    bare = _bare_npz(artifact)
    if bare is not None:
        if as_json:
            return _emit_json({"path": str(artifact), "manifest": None, "arrays": bare})
        click.echo(f"{artifact}: NPZ file without an artifact manifest beside it (nothing verified); arrays:")
        for a in bare:
            click.echo(f"  {a['name']}: {a['dtype']} {tuple(a['shape'])}")
        return
    targets = _show_targets(artifact)
    arrays = artifact.suffix == ".npz" or _verbosity() > 0
    if len(targets) == 1 and not artifact.is_dir():
        doc = _show_document(targets[0], arrays)
        return _emit_json(doc) if as_json else _print_show(doc)
    docs, failed = [], []
    for i, target in enumerate(targets):
        try:
            doc = _show_document(target, arrays)
        except AuvctlError as exc:
            failed.append({"path": str(target), "error": str(exc)})
            if not as_json:
                click.echo(f"Error: {exc}", err=True)
            continue
        docs.append(doc)
        if not as_json:
            if i:
                click.echo("")
            _print_show(doc)
    if as_json:
        _emit_json({"folder": str(artifact), "artifacts": docs, "errors": failed})
    if failed:
        raise click.ClickException(f"{len(failed)} of {len(targets)} artifacts failed verification (above)")


def _show_document(manifest: Path, arrays: bool) -> dict:
    """What `show` prints of one artifact (verified), as a plain dict."""
    _check_manifest_tree(manifest)
    from .artifacts import provenance_chain, read_artifact
    art = read_artifact(manifest)
    prov = art.provenance
    doc = {"path": str(art.path), "kind": prov["kind"], "schema_version": prov["schema_version"],
           "created": prov["created"], "command": prov["command"], "spec": prov.get("spec"),
           "tool": prov["tool"], "libraries": prov["libraries"], "files": art.manifest.get("files") or {},
           "summary": art.summary,
           "provenance_chain": [{k: node[k] for k in ("path", "depth", "kind", "sha256", "created")}
                                for node in provenance_chain(manifest)]}
    if arrays:
        doc["arrays"] = [{"name": k, "dtype": str(v.dtype), "shape": list(v.shape)} for k, v in art.arrays.items()]
    return doc


def _print_show(doc: dict) -> None:
    import yaml
    click.echo(f"{doc['path']}: {doc['kind']} (schema {doc['schema_version']}), created {doc['created']}")
    click.echo(f"  command: {doc['command']}")
    if doc.get("spec"):
        click.echo(f"  spec: {doc['spec']['path']} sha256 {doc['spec']['sha256'][:16]}")
    click.echo(f"  auvctl {doc['tool']['auvctl']} (git {doc['tool']['git_commit'] or 'n/a'}); " +
               ", ".join(f"{k} {v}" for k, v in doc["libraries"].items()))
    click.echo("summary:")
    click.echo("  " + yaml.safe_dump(doc["summary"], sort_keys=False, width=100).replace("\n", "\n  ").rstrip())
    if "arrays" in doc:
        click.echo("arrays (" + Path(doc["path"]).with_suffix(".npz").name + "):" if doc["arrays"] else
                   "arrays: none (no NPZ data file)")
        for a in doc["arrays"]:
            click.echo(f"  {a['name']}: {a['dtype']} {tuple(a['shape'])}")
    click.echo("provenance chain (all hashes verified):")
    for node in doc["provenance_chain"]:
        click.echo(f"  {'  ' * node['depth']}{node['kind']}: {node['path']} sha256 {node['sha256'][:16]} "
                   f"({node['created']})")


def _bare_npz(path: Path):
    """The arrays of an .npz file that no manifest beside it lists (None for anything else)."""
    if path.suffix != ".npz" or not path.is_file():
        return None
    manifest = path.with_suffix(".yaml")
    if manifest.is_file():
        return None  # shown (or refused) through its manifest
    import zipfile

    import numpy as np
    from .errors import ArtifactError
    try:
        with np.load(path, allow_pickle=False) as z:
            return [{"name": k, "dtype": str(z[k].dtype), "shape": list(z[k].shape)} for k in z.files]
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ArtifactError(f"{path}: not a readable NPZ file (numpy.load refused it)") from exc


# ---- daily use (issue 14 item 5): init, status, diff, run --json ----------------------------------------

@main.command(context_settings=CONTEXT)
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--from", "source", default="study", metavar="NAME",
              help="The study to expand: a built-in name or a spec path (default: study).")
@click.option("--force", is_flag=True, help="Overwrite FILE if it exists.")
@domain_errors
def init(file, source, force):
    """Write a fully expanded study spec to FILE: every key with its value, unit, meaning and default.

    The file loads to the same validated spec as the source (edit it, then `auvctl check FILE`).
    It is not overwritten unless --force; it is written atomically.
    """
    from .atomic import atomic_write_bytes
    from .errors import SpecError
    from .spec import load_study, resolve_vehicle
    from .spec_template import expanded_study_text
    study = load_study(source)
    if (file.exists() or file.is_symlink()) and not force:
        raise click.ClickException(f"{file}: already exists; pass --force to overwrite it")
    atomic_write_bytes(file, expanded_study_text(study, source).encode("utf-8"))
    try:
        resolve_vehicle(study.spec["vehicle"], file)
    except SpecError:
        click.echo(f"warning: {file}: vehicle {study.spec['vehicle']!r} is not beside it: copy "
                   f"{study.vehicle_path} into {file.parent or '.'} (or name a built-in vehicle)", err=True)
    click.echo(f"wrote {file}: study '{study.spec['name']}' expanded from {source} (every key with its default)")


@main.command(context_settings=CONTEXT)
@spec_argument
@out_option
@json_option
@domain_errors
def status(spec, out_dir, as_json):
    """What `auvctl run` would do now, and why, without running anything.

    For every stage: up to date, or would run and why: a changed spec key with its old and
    new value, a parent that would be remade first, a missing or edited artifact.
    """
    from .status import WOULD_RUN, pipeline_status
    study = _load(spec)
    out = _out_dir(study, out_dir)
    rows = pipeline_status(study, out)
    runs = [r for r in rows if r.state == WOULD_RUN and r.command == "auvctl run"]
    in_run = [r for r in rows if r.command == "auvctl run" and r.state != "not in the spec"]
    if as_json:
        return _emit_json({"spec": str(study.path), "out": str(out), "stages": [r.plain() for r in rows],
                           "would_run": [r.stage for r in runs]})
    width = max(len(r.stage) for r in rows)
    for r in rows:
        by = f" (by {r.command})" if r.command != "auvctl run" else ""
        click.echo(f"{r.stage:<{width}}  {r.state}{by}" + (f": {r.reason}" if r.reason else ""))
        if _verbosity() > 0:
            for c in r.changes:
                click.echo(f"    {c.text()}")
    click.echo(f"{out}: {len(runs)} of {len(in_run)} stages would run (auvctl run)" if runs
               else f"{out}: every stage of auvctl run is up to date")


@main.command(context_settings=CONTEXT)
@click.argument("run_a", type=click.Path(path_type=Path))
@click.argument("run_b", type=click.Path(path_type=Path))
@json_option
@domain_errors
def diff(run_a, run_b, as_json):
    """Compare two run folders: parameters (spec and vehicle, key by key) and headline metrics.

    Metrics as recorded in the artifacts (verified): mu upper/lower bounds and orders, per
    controller NP/RS/RP, per case and controller IAE, overshoot and fin limit occupancy, the
    working range; each with B - A and the relative change.
    """
    from .run_diff import diff_runs
    d = diff_runs(run_a, run_b)
    if as_json:
        return _emit_json(d.plain())
    click.echo(f"parameters ({run_a} -> {run_b}):")
    for c in d.parameters:
        click.echo(f"  {c.text()}")
    if not d.parameters:
        click.echo("  none differ (same spec sections and vehicle)")
    for note in d.notes:
        click.echo(f"  note: {note}")
    width = max([len(f"{m.name} [{m.unit}]") for m in d.metrics] + [6])
    click.echo(f"headline metrics:\n  {'metric':<{width}} {'A':>11} {'B':>11} {'B - A':>11} {'rel':>8}")
    for m in d.metrics:
        rel = f"{100 * m.relative:+.1f}%" if m.relative == m.relative else "-"
        delta = _num(m.delta, "+.4g") if m.delta == m.delta else "-"
        click.echo(f"  {m.name + ' [' + m.unit + ']':<{width}} {_num(m.a, '.4g'):>11} {_num(m.b, '.4g'):>11} "
                   f"{delta:>11} {rel:>8}")
    changed = sum(1 for m in d.metrics if not (m.a == m.b or (m.a != m.a and m.b != m.b)))
    click.echo(f"{len(d.parameters)} parameter(s) differ; {changed} of {len(d.metrics)} headline metrics differ")


def _run_summary(outcomes, out: Path, total: float) -> dict:
    """`auvctl run --json`: every stage's outcome and the headline results of the run."""
    from .artifacts import read_artifact
    by = {o.name: o for o in outcomes}
    doc = {"out": str(out), "seconds": total,
           "stages": [{"stage": o.name, "ran": o.ran, "reason": o.reason, "seconds": o.seconds,
                       "manifest": str(o.manifest) if o.manifest.exists() else None} for o in outcomes]}
    lin = read_artifact(by["linearize"].manifest).summary
    doc["trim"] = lin["trim"]["free_inputs"]
    doc["open_loop_poles"] = lin["poles"]
    if by["design mu"].manifest.exists():
        mu = read_artifact(by["design mu"].manifest).summary
        doc["mu"] = {"controller_order": mu["controller_order"], **mu["mu_true_plant"]}
    if "simulate" in by and by["simulate"].manifest.exists():
        from .simulation.metrics import channel_summary, saturation_rows
        s = read_artifact(by["simulate"].manifest).summary
        sat = {(r.case, r.controller): r for r in saturation_rows(s)}
        doc["simulation"] = [{"case": case, "controller": ctrl, "status": m["status"], **channel_summary(m),
                              "angle_limit_pct": sat[(str(case), str(ctrl))].angle_limit_pct,
                              "rate_limit_pct": sat[(str(case), str(ctrl))].rate_limit_pct}
                             for case, per in s["cases"].items() for ctrl, m in per.items()]
        doc["working_range"] = (s.get("range_search") or {}).get("results")
    if "compare" in by and by["compare"].manifest.exists():
        doc["conclusions"] = [c.headline for c in _comparison(read_artifact(by["compare"].manifest)).conclusions]
    if "report" in by and by["report"].manifest.exists():
        doc["report"] = str(by["report"].manifest.with_suffix(".html"))
    return doc


@main.command(context_settings=CONTEXT)
@spec_argument
@out_option
@click.option("--force", is_flag=True, help="Rerun every stage, even those that are up to date.")
@json_option
@domain_errors
def run(spec, out_dir, force, as_json):
    """Run the whole pipeline on SPEC: linearize, designs, analyze, simulate, compare, variants, schedule, report.

    The variants stage (when SPEC has variants) runs linearize .. compare once more per
    variant, in <run folder>/variants/<name>/; the schedule stage (when SPEC has a schedule)
    linearize .. analyze at each operating point, in <run folder>/schedule/<point>/. Stages whose inputs (spec sections, vehicle, parent artifacts, auvctl version) are
    unchanged are skipped; the log says why each stage ran or was skipped.
    """
    import time as _time

    from .artifacts import read_artifact
    from .pipeline import run_pipeline
    study = _load(spec)
    out = _out_dir(study, out_dir)
    t0 = _time.perf_counter()
    outcomes = run_pipeline(study, out, force=force, command=_command_line(),
                            log=_log, progress=_progress)
    total = _time.perf_counter() - t0
    by = {o.name: o for o in outcomes}
    if as_json:
        return _emit_json(_run_summary(outcomes, out, total))
    click.echo(f"pipeline finished in {total:.1f} s ({sum(o.ran for o in outcomes)} of {len(outcomes)} "
               f"stages ran); artifacts in {out}")
    lin = read_artifact(by["linearize"].manifest).summary
    for name, value in lin["trim"]["free_inputs"].items():
        click.echo(f"  trim {name} = {_num(value, '.2f')}; open-loop poles: " + ", ".join(
            _complex(p, ".3g") for p in lin["poles"]))
    if "design mu" in by:
        mu = read_artifact(by["design mu"].manifest).summary
        m = mu["mu_true_plant"]
        click.echo(f"  mu controller: order {mu['controller_order']}, mu upper bound "
                   f"{_num(m['mu_upper_bound_peak'], '.3g')}, lower bound {_num(m['mu_lower_bound_peak'], '.3g')}")
    if "simulate" in by:
        _print_simulation_summary(read_artifact(by["simulate"].manifest).summary)
    if "compare" in by:
        for c in _comparison(read_artifact(by["compare"].manifest)).conclusions:
            click.echo(f"  {c.headline}")
    if "variants" in by and by["variants"].reason != "not in the spec":
        _print_variants_summary(read_artifact(by["variants"].manifest).summary)
    if "schedule" in by and by["schedule"].reason != "not in the spec":
        _print_schedule_summary(read_artifact(by["schedule"].manifest).summary)
    if "report" in by:
        click.echo(f"report: {by['report'].manifest.with_suffix('.html')}")


def _comparison(art):
    """The typed record of a compare artifact's summary."""
    from .comparison import Comparison
    return Comparison.from_dict(art.summary, str(art.path))


def _print_variants_summary(s):
    """The variants beside the study: one line per (variant, controller), case A (variants.yaml)."""
    from .artifacts import fval
    click.echo(f"{'variant':<12}{'controller':<30}{'mu upper':>9}{'mu lower':>9}{'order':>6}{'A: IAE sum':>11}"
               f"{'overshoot':>10}{'angle lim':>10}{'rate lim':>9}{'range':>8}  fin bias within 0.01 rad")
    from .variant_records import VariantsSummary
    for r in VariantsSummary.from_dict(s).rows:
        if r.same_design_as_study:
            continue
        a = r.cases.get("A")

        def case(name):
            return None if a is None else getattr(a, name)
        rng = None if r.range is None else r.range.largest_passing_rad
        within = None if r.fin_bias is None else r.fin_bias.time_within_0p01_rad_s
        within = ("n/a" if within is None else "never" if _num(within) == "nan" else
                  "at once (0 s)" if fval(within) == 0 else f"after {_num(within, '.3g')} s")
        click.echo(f"{r.variant:<12}{r.label:<30}{_num(r.mu_upper_bound, '.4g'):>9}"
                   f"{_num(r.mu_lower_bound, '.4g'):>9}{r.design['order']:>6}{_num(case('iae_sum'), '.4f'):>11}"
                   f"{_num(case('overshoot_max_pct'), '.1f'):>9}%{_num(100 * fval(case('angle_limit_fraction')), '.1f'):>9}%"
                   f"{_num(100 * fval(case('rate_limit_fraction')), '.1f'):>8}%{_num(rng, '.3g'):>8}  {within}")
    click.echo("(mu: robust-performance upper and lower bounds with each run folder's weights; case A; range: largest "
               "passing amplitude [rad]; rows of a variant that keeps the study's design are not repeated)")


@main.command(context_settings=CONTEXT)
@spec_argument
@out_option
@click.option("-c", "--controller", "controllers", multiple=True, type=click.Choice(["smc", "mu", "lqr"]),
              help="Simulate only these controllers (default: simulate.controllers of the spec).")
@domain_errors
def simulate(spec, out_dir, controllers):
    """Run every scenario with every controller on the nonlinear vehicle, and the range search.

    Writes simulate.yaml (metrics per case, controller and channel; working ranges)
    and simulate.npz (time series).
    """
    path, s = _run_one("simulate", spec, out_dir, controllers=list(controllers) or None)
    _print_simulation_summary(s)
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
                row += f"{_num(m['channels'][ch]['iae'], '.4f'):>11}"
            nl = channel_summary(m)
            li = channel_summary(m["linear"]) if "linear" in m else None
            row += f"{_num(nl['iae_sum'], '.4f'):>9}" + (f"{_num(li['iae_sum'], '.4f'):>8}" if li else f"{'-':>8}")
            row += f"{_num(nl['overshoot_max_pct'], '.1f'):>10}%" + (f"{_num(li['overshoot_max_pct'], '.1f'):>7}%" if li else f"{'-':>8}")
            r = sat[(case, ctrl)]
            click.echo(row + f"{_num(r.angle_limit_pct, '.1f'):>10}%{_num(r.rate_limit_pct, '.1f'):>9}%")
    click.echo("(lin: the linear prediction, same controller on the linear model without fin limits; "
               "overshoot: max over the channels; angle/rate lim: time with any fin within "
               f"{100 * (s.get('settings') or {}).get('fin_limit_tolerance', 0.01):g} % of its limit)")
    rs = s.get("range_search")
    if rs:
        for ctrl, r in rs["results"].items():
            lo, hi = r["largest_passing_amplitude_rad"], r["smallest_failing_amplitude_rad"]
            click.echo(f"working range ({ctrl}): tracks {_num(lo) if lo is not None else 'nothing'} rad"
                       + (f", fails at {_num(hi, '.3g')} rad" if hi is not None else " (the maximum tried)"))


@main.command(context_settings=CONTEXT)
@spec_argument
@out_option
@domain_errors
def schedule(spec, out_dir):
    """Gain schedule: linearize .. analyze at each operating point of SPEC's schedule, the design grid.

    Needs a schedule section in SPEC. Each point runs in <run folder>/schedule/<point>/ (seeded
    with the study's artifacts it would make identically, when present); schedule.yaml holds the
    points and, per controller, every design on every point's plant (stability, margins, mu bounds).
    """
    path, s = _run_one("schedule", spec, out_dir)
    _print_schedule_summary(s)
    click.echo(f"wrote {path}")


def _print_schedule_summary(s):
    """Per point and controller its own design's margins and mu; the study point's designs at the others."""
    click.echo(f"{'point':<8}{'controller':<12}{'stable':>7}{'max Re':>10}{'GM dB':>7}{'PM deg':>8}{'disk':>6}"
               f"{'RS mu (up=low)':>15}{'RP mu upper':>12}{'RP mu lower':>12}")
    from .schedule import own_designs
    from .schedule_records import ScheduleSummary
    s = ScheduleSummary.from_dict(s, "schedule.yaml")

    def at(record, name):
        return None if record is None else getattr(record, name)
    for _, p, c, e in own_designs(s):
        m, rp, rs = e.min_loop_margins, e.robust_performance, e.robust_stability
        click.echo(f"{p.name:<8}{c:<12}{'yes' if e.closed_loop_stable else 'NO':>7}"
                   f"{_num(e.closed_loop_max_real_pole, '.3g'):>10}{_num(at(m, 'gain_margin_db'), '.3g'):>7}"
                   f"{_num(at(m, 'phase_margin_deg'), '.3g'):>8}{_num(at(m, 'disk_margin'), '.3g'):>6}"
                   f"{_num(at(rs, 'mu_upper_bound_peak'), '.4g'):>15}{_num(at(rp, 'mu_upper_bound_peak'), '.4g'):>12}"
                   f"{_num(at(rp, 'mu_lower_bound_peak'), '.4g'):>12}")
    fixed = s.fixed_design
    if fixed:
        for c, f in fixed.controllers.items():
            cells = ", ".join(f"{r.plant_point} " + (f"disk {_num(r.min_disk_margin, '.3g')}" if r.stable
                                                     else "UNSTABLE") for r in f.plants)
            click.echo(f"  {c} designed at {fixed.design_point}: {cells}")
    for c, w in s.worst_transfer.items():
        click.echo(f"  least margin away from its point, {c}: designed at {w.design_point}, on {w.plant_point}: "
                   + (f"disk margin {_num(w.min_disk_margin, '.3g')}, phase margin "
                      f"{_num(w.min_phase_margin_deg, '.3g')} deg" if w.stable else
                      f"UNSTABLE (max Re {_num(w.max_real_pole, '.3g')} 1/s)"))
    click.echo("(own design at each point: smallest loop-at-a-time margins, robust stability mu (exact for its one "
               "full block: upper bound = lower bound), robust performance mu upper and lower bounds; schedule.yaml "
               "has every design on every plant)")


@main.command(context_settings=CONTEXT)
@spec_argument
@out_option
@domain_errors
def robustness(spec, out_dir):
    """Robust stability margin and worst-case gains over real parameter ranges, worst cases simulated.

    Needs a robustness section in SPEC. Per controller: the margin (guaranteed lower bound
    from the mu upper bound, upper bound from an eigenvalue-verified destabilising set),
    the worst-case gains and the worst cases on the nonlinear vehicle judged by the
    campaign's criteria. Writes robustness.yaml and robustness.npz.
    """
    path, s = _run_one("robustness", spec, out_dir)
    _print_robustness_summary(s)
    click.echo(f"wrote {path}")


def _print_robustness_summary(s):
    from .robustness_records import RobustnessSummary
    s = RobustnessSummary.from_dict(s)
    syn = s.synthesis
    if syn:
        mm, cd = syn["mixed_mu"], syn.get("complex_design_on_same_problem")
        click.echo(f"mixed-mu design over {_num(syn['range_scale'], '.3g')} x the ranges: order {syn['order']}, mixed mu "
                   f"{_num(mm['mu_upper_bound_peak'], '.4g')} (upper bound) .. {_num(mm['mu_lower_bound_peak'], '.4g')} "
                   f"(lower bound)" + (f"; the mu design on the same problem {_num(cd['mu_upper_bound_peak'], '.4g')} "
                                       f"(upper) .. {_num(cd['mu_lower_bound_peak'], '.4g')} (lower)" if cd else ""))
    for name, c in s.controllers.items():
        m = c.margin
        click.echo(f"{name}: robust stability margin {_num(m.lower, '.4g')} ({m.lower_label}) .. "
                   f"{_num(m.upper, '.4g')} ({m.upper_label})")
        rp = c.robust_performance
        if rp:
            click.echo(f"  robust performance over the ranges: mu {_num(rp.upper_peak, '.4g')} (upper bound) .. "
                       f"{_num(rp.lower_peak, '.4g')} (lower bound)")
        for ch, g in c.worst_case_gain.items():
            click.echo(f"  worst-case {ch} gain over {_num(g.scale, '.3g')} x the ranges: {_num(g.gain_lower, '.4g')}"
                       f" (found) .. {_num(g.gain_upper, '.4g')} (guaranteed); nominal {_num(g.nominal_gain, '.4g')}")
        for row in c.nonlinear:
            cases = ", ".join(f"{sc} {'passes' if v['passed'] else 'FAILS'}" for sc, v in row.cases.items())
            click.echo(f"  {row.label} (scaling {_num(row.scaling, '.3g')}): linear loop "
                       f"{'stable' if row.linear_stable else 'UNSTABLE'}" + (f"; nonlinear: {cases}" if cases else ""))


@main.command(context_settings=CONTEXT)
@spec_argument
@out_option
@domain_errors
def mission(spec, out_dir):
    """Fly the spec's mission (speed change, dive, LOS waypoints, current) with each controller.

    Needs a mission section in SPEC. Each controller of mission.controllers flies fixed-point
    (the study's design) and, when the run folder has schedule.yaml, scheduled over speed.
    Writes mission.yaml (cross-track, depth, heading and speed errors, fin usage, time to
    each waypoint) and mission.npz (time series).
    """
    path, s = _run_one("mission", spec, out_dir)
    click.echo(f"{'run':<16}{'status':<11}{'x-track RMS':>12}{'max':>8}{'depth RMS':>11}{'max':>8}"
               f"{'heading RMS':>13}{'rate lim':>10}{'path dev':>10}  waypoints [s]")
    from .simulation.mission_metrics_record import MissionSummary
    s = MissionSummary.from_dict(s, str(path))
    for label, m in s.runs.items():
        wps = ", ".join("-" if v is None else _num(v, ".0f") for v in m.waypoint_times_s)
        click.echo(f"{label:<16}{m.status:<11}{_num(m.cross_track_rms_m, '.2f'):>10} m"
                   f"{_num(m.cross_track_max_m, '.1f'):>6} m{_num(m.depth_error_rms_m, '.2f'):>9} m"
                   f"{_num(m.depth_error_max_m, '.2f'):>6} m{_num(m.heading_error_rms_rad, '.3f'):>9} rad"
                   f"{_num(100 * m.fins.rate_limit_fraction, '.1f'):>9}%{_num(m.path_deviation_max_m, '.1f'):>8} m  {wps}")
    for k, v in s.notes.items():
        click.echo(f"{k}: {v}")
    click.echo(f"wrote {path}")


@main.command(context_settings=CONTEXT)
@spec_argument
@out_option
@domain_errors
def compare(spec, out_dir):
    """Compare the SMC and mu designs and check the study's conclusions (one rule for every row).

    Reads both designs and, when present, the analysis and the simulations; writes
    compare.yaml (rule, rows, verdicts with their rules and evidence, headlines).
    """
    path, s = _run_one("compare", spec, out_dir)
    from .comparison import Comparison
    for c in Comparison.from_dict(s, str(path)).conclusions:
        click.echo(c.headline)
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
    from .report_records import ReportSummary
    path, s = _run_one("report", spec, out_dir)
    s = ReportSummary.from_dict(s)
    click.echo(f"sections: {', '.join(s.sections)}")
    if s.stages_missing:
        click.echo(f"not in this run folder: {', '.join(s.stages_missing)}")
    click.echo(f"wrote {path.parent / s.html}")


def dask_options(f):
    """The Dask cluster options of the campaign and the sweep (auvctl.campaign.executor.connect_scheduler)."""
    for option in reversed((
            click.option("--scheduler", default=None, metavar="ADDRESS",
                         help="Run on an existing Dask distributed cluster, e.g. tls://host:8786 (tcp:// only on "
                              "this machine, or with --insecure-scheduler)."),
            click.option("--tls-ca-file", type=click.Path(exists=True, dir_okay=False), default=None,
                         help="TLS: the CA certificate that signed the scheduler's certificate."),
            click.option("--tls-cert", type=click.Path(exists=True, dir_okay=False), default=None,
                         help="TLS: this client's certificate (the scheduler authenticates it)."),
            click.option("--tls-key", type=click.Path(exists=True, dir_okay=False), default=None,
                         help="TLS: this client's private key (if not inside --tls-cert)."),
            click.option("--dask-config", type=click.Path(exists=True, dir_okay=False), default=None,
                         help="A Dask configuration file (YAML) with distributed.comm.tls settings."),
            click.option("--insecure-scheduler", is_flag=True,
                         help="Accept an unencrypted, unauthenticated scheduler on another machine: only for a "
                              "trusted cluster on a private network (the client unpickles what it returns)."))):
        f = option(f)
    return f


def _dask_client(scheduler, tls, insecure_scheduler):
    """A Client to ``scheduler`` (None without it); the TLS options only with a scheduler."""
    if scheduler is None:
        if any(tls) or insecure_scheduler:
            raise click.UsageError("the TLS options and --insecure-scheduler apply to --scheduler only")
        return None
    from .campaign.executor import connect_scheduler, security_from
    return connect_scheduler(scheduler, security_from(*tls), allow_insecure=insecure_scheduler)


@main.command(context_settings=CONTEXT)
@spec_argument
@out_option
@click.option("-n", "--samples", type=click.IntRange(min=1), default=None,
              help="Number of samples (default: campaign.samples of the spec).")
@click.option("-j", "--workers", type=click.IntRange(min=1), default=None,
              help="Local worker processes (default: all cores).")
@dask_options
@domain_errors
def campaign(spec, out_dir, samples, workers, scheduler, tls_ca_file, tls_cert, tls_key, dask_config,
             insecure_scheduler):
    """Monte Carlo robustness campaign over the spec's uncertain parameters.

    Deterministic (each sample's random streams derive from the campaign seed and its
    index) and resumable (finished chunks are kept). Needs the design artifacts
    (auvctl run first).
    """
    from .artifacts import read_artifact
    from .spec import check_campaign_samples
    from .pipeline import run_stage
    study = _load(spec)
    if samples is not None:
        check_campaign_samples(study, samples, "--samples")
    tls = (tls_ca_file, tls_cert, tls_key, dask_config)
    if scheduler is None and (any(tls) or insecure_scheduler):
        raise click.UsageError("the TLS options and --insecure-scheduler apply to --scheduler only")
    out = _out_dir(study, out_dir)
    client = _dask_client(scheduler, tls, insecure_scheduler)
    try:
        path = run_stage("campaign", study, out, _command_line(), _progress, workers=workers,
                         scheduler=client, samples=samples)
    finally:
        if client is not None:
            client.close()
    from .campaign_records import CampaignSummary
    s = CampaignSummary.from_dict(read_artifact(path).summary)
    for sc, per in s.results.items():
        for ctrl, r in per.items():
            lo, hi = r.success_rate_ci95
            click.echo(f"case {sc}, {ctrl}: success {_num(r.success_rate, '.1%')} (95 % CI {_num(lo, '.1%')}-"
                       f"{_num(hi, '.1%')}), {r.diverged} diverged; IAE sum p50 "
                       f"{_num(r.percentiles['iae_sum']['p50'], '.3g')}, "
                       f"p95 {_num(r.percentiles['iae_sum']['p95'], '.3g')}")
    tp = s.throughput_simulations_per_minute
    click.echo(f"{s.simulations} simulations in {_num(s.wall_time_s, '.1f')} s ({_num(tp, '.0f')} per minute) "
               f"on {s.executed_on}")
    click.echo(f"wrote {path}")


@main.command(context_settings=CONTEXT)
@spec_argument
@out_option
@click.option("-j", "--workers", type=click.IntRange(min=1), default=None,
              help="Local worker processes, one design point each (default: all cores).")
@click.option("--force", is_flag=True, help="Recompute every point (and the study's stages), even if up to date.")
@dask_options
@domain_errors
def sweep(spec, out_dir, workers, force, scheduler, tls_ca_file, tls_cert, tls_key, dask_config, insecure_scheduler):
    """Design sweep over the spec's sweep section: every point run as a study variant, Pareto fronts.

    Runs the study's stages linearize .. compare first (skipped when up to date), then each
    design point in <run folder>/sweep/<point id>/ (seeded with the study's artifacts it
    does not change; a point whose artifacts are up to date is skipped, so an interrupted
    sweep resumes), and writes sweep.yaml: each point's objectives and constraints, the
    Pareto front and the best point per controller, the sensitivities. `auvctl report`
    then adds its chapter. With sweep.search, a differential evolution per controller
    follows; with sweep.conclusions_at_best (default), the study is run once more with each
    controller's best design and its verdicts set beside the study's.

    The points run on -j local processes or, with --scheduler, on a Dask cluster whose
    workers see the run folder at the same path (this machine, or a shared file system);
    the results do not depend on where they ran.
    """
    from .artifacts import read_artifact
    from .pipeline import FORCE, SWEEP, run_pipeline, run_stage, why_stale
    from .stages.variants import VARIANT_STAGES
    study = _load(spec)
    if study.spec.get("sweep") is None:
        from .errors import SpecError
        raise SpecError(study.path, "sweep", "a sweep section (auvctl sweep runs it)", "nothing")
    tls = (tls_ca_file, tls_cert, tls_key, dask_config)
    if scheduler is None and (any(tls) or insecure_scheduler):
        raise click.UsageError("the TLS options and --insecure-scheduler apply to --scheduler only")
    out = _out_dir(study, out_dir)
    run_pipeline(study, out, force=force, only=VARIANT_STAGES, command=_command_line(), log=_log, progress=_progress)
    from .stages.sweep import points_changed
    reason = "forced (--force)" if force else why_stale(SWEEP, study, out)
    if reason is None:
        reason = points_changed(out)
    if reason is None:
        _log("sweep: up to date, skipped (inputs unchanged)")
        path = out / SWEEP.manifest
    else:
        _log(f"sweep: running ({reason})")
        token = FORCE.set(bool(force))
        client = _dask_client(scheduler, tls, insecure_scheduler)
        try:
            path = run_stage("sweep", study, out, _command_line(), _progress, workers=workers, scheduler=client)
        finally:
            FORCE.reset(token)
            if client is not None:
                client.close()
    _print_sweep_summary(read_artifact(path).summary)
    click.echo(f"wrote {path}")


def _print_sweep_summary(s):
    """Per controller: points, failed, feasible, the front's size, the best point beside the study's design."""
    from .sweep_records import SweepSummary
    s = SweepSummary.from_dict(s)
    names = [o["metric"] for o in s.objectives]
    by_id = {p.id: p for p in s.points}
    for c, r in s.controllers.items():
        click.echo(f"{c}: {r.points} points, {r.failed} failed, {r.feasible} feasible "
                   f"({_num(r.feasible_fraction, '.0%')}), Pareto front of {len(r.pareto)}")
        rows = [("study", s.study.designs[c])] + ([("best " + r.best, by_id[r.best])] if r.best else [])
        for label, p in rows:
            vals = ", ".join(f"{k} = {_num(v, '.4g')}" for k, v in p.values.items())
            objs = ", ".join(f"{n} = {_num(p.objectives[n], '.4g')}" for n in names)
            click.echo(f"  {label}: {vals}; {objs}" + ("" if p.feasible else " (infeasible)"))
        sr = (s.search or {}).get(c)
        if sr:
            best = by_id.get(sr.best) if sr.best else None
            found = (", ".join(f"{k} = {_num(v, '.4g')}" for k, v in best.values.items()) + "; "
                     + ", ".join(f"{n} = {_num(best.objectives[n], '.4g')}" for n in names)) if best else \
                "no feasible point"
            click.echo(f"  search: {sr.distinct_points} points ({sr.new_points} not sampled), {sr.feasible} feasible, "
                       f"{sr.generations} generations; best {sr.best or '-'}: {found}")
    t = s.conclusions_at_best or {}
    if t.get("status") == "ok":
        changed = ", ".join(t["changed"]) or "none"
        click.echo(f"conclusions at each method's best ({t['folder']}): verdicts changed: {changed}")
        for v in t["verdicts"]:
            alone = "".join(f"; only {c} tuned: {a}" for c, a in (v.get("tuned_alone") or {}).items())
            click.echo(f"  ({v['key']}) hand-tuned: {v['hand_tuned']}{alone}; tuned: {v['tuned']}")
    elif t:
        click.echo(f"conclusions at each method's best: {t['status']} ({t.get('error') or t.get('reason')})")


@main.command("spec-reference", context_settings=CONTEXT)
def spec_reference():
    """Print every spec key with its expected value, unit, default and meaning (Markdown).

    A default is the value a key takes when it is absent; `auvctl init FILE` writes a spec
    with every key and its default. "required": the key must be given.
    """
    from .spec import STUDY_SCHEMA, VEHICLE_SCHEMA
    from .schema import reference_rows
    from .spec_template import default_text
    for title, node in (("Study spec", STUDY_SCHEMA), ("Vehicle spec", VEHICLE_SCHEMA)):
        click.echo(f"## {title}\n\n| key | expected | unit | default | meaning |\n|---|---|---|---|---|")
        for row in reference_rows(node):
            key, expected, unit, default, doc = (c.replace("|", "\\|") for c in (
                row.key, row.expected, row.unit, default_text(row), row.doc))
            click.echo(f"| `{key}` | {expected} | {unit} | `{default}` | {doc} |" if default != "required" else
                       f"| `{key}` | {expected} | {unit} | required | {doc} |")
        click.echo("")
    from . import limits as L
    from . import spec as S
    from . import schedule as SCH
    from .schema import DEFAULT_MAGNITUDE, MAX_ITEMS, MAX_TEXT
    click.echo("## Rules and limits\n")
    for line in (
            f"- Every error of a spec is reported at once, each with file, key path, expected and received.",
            f"- `name` (the default output folder `runs/<name>`, which must resolve inside `runs/`): "
            f"{S.SLUG_RULE}.",
            f"- `vehicle`: a file inside the study's folder (symbolic links resolved) or a built-in spec; "
            f"elsewhere only with `--allow-external-vehicle`.",
            f"- Spec files: regular files only (no device, fifo or directory), at most {S.MAX_SPEC_BYTES} bytes, "
            f"YAML collections nested at most {S.MAX_YAML_DEPTH} deep and at most {S.MAX_YAML_NODES} nodes; "
            f"messages never echo a file's content beyond the offending key and value (cut to 60 characters).",
            f"- A number without its own range: |x| <= {DEFAULT_MAGNITUDE:g}; a list or mapping: at most "
            f"{MAX_ITEMS} items; a text: at most {MAX_TEXT} characters; a boolean is not a number.",
            f"- `variants`: at most {S.MAX_VARIANTS}; a name: {S.SLUG_RULE}, not `study`. A variant's spec is the "
            f"study's with its overrides deep-merged into the study's sections (defaults filled in; mappings key by "
            f"key, lists replaced) and is checked like a study spec; an error is named at "
            f"`variants.<name>.overrides.<key>` when it lies in an overridden key, else `variants.<name>: <key>`.",
            f"- `schedule`: {SCH.MIN_POINTS} to {SCH.MAX_POINTS} speeds, strictly increasing, with distinct point "
            f"names (`u` + the speed with `p` for the decimal point, at most {SCH.NAME_DECIMALS} decimals: u1p5, "
            f"u2p0); `pitch`, when given, one value per speed. A point's spec is the study's with "
            f"`operating_point.speed` and `operating_point.attitude[1]` replaced, checked like a study spec.",
            f"- Sample times: {S.SAMPLE_TIME_RANGE[0]:g} to {S.SAMPLE_TIME_RANGE[1]:g} s; times and durations "
            f"at most {S.MAX_TIME_S:g} s; a scenario at least one sample of each controller long.",
            f"- The simulate stage: at most {L.MAX_SIMULATION_MEMORY_BYTES / 2**30:g} GiB estimated memory and "
            f"{L.MAX_SIMULATION_TIME_S / 3600:g} h estimated CPU time (auvctl.limits: "
            f"8 (N + 1)(46 + 2 fins + controller states) bytes per run of N samples, twice for the artifact; "
            f"{L.RK4_SUBSTEP_S * 1e6:g} us per RK4 sub-step; a mu controller counted with "
            f"{L.MU_ORDER_ESTIMATE} states unless design_mu.reduce_order is set).",
            f"- A campaign: at most {S.MAX_CAMPAIGN_SAMPLES} samples (spec and `-n`), "
            f"{L.MAX_CAMPAIGN_MEMORY_BYTES / 2**30:g} GiB estimated memory and "
            f"{L.MAX_CAMPAIGN_CPU_TIME_S / 86400:g} days estimated CPU time."):
        click.echo(line)


# --- export (issue 14) -------------------------------------------------------------------------------


@main.command(context_settings=CONTEXT)
@click.argument("run_folder", metavar="RUN", type=click.Path(path_type=Path))
@click.option("-c", "--controller", required=True, type=click.Choice(["mu", "smc", "lqr"]),
              help="The designed controller to export.")
@click.option("--to", "fmt", required=True, type=click.Choice(["mat", "json", "c"]),
              help="mat: MATLAB/Octave (ss-ready A, B, C, D, Ts); json: the same, full precision; "
                   "c: C99 header, source and a harness of the sampled controller.")
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="File to write (mat, json) or folder (c); default: <study>_<controller>.<to> "
                   "(c: <study>_<controller>_c/) in the current folder.")
@click.option("--spec", default=None, metavar="SPEC",
              help="The study spec of the run, if the one recorded in its artifacts has moved.")
@domain_errors
def export(run_folder, controller, fmt, out, spec):
    """Export a designed controller of the run folder RUN as .mat, JSON or C99 code.

    What is exported is what the simulator runs (the sampled controller with its
    anti-windup; the SMC's law and Kalman estimator), with the operating point, the
    fin limits, units and provenance (spec hash, the artifacts read and their sha256).
    Every artifact read is verified; files are written atomically.
    """
    from .api import load_run
    from .export import export_controller
    for path in export_controller(load_run(run_folder, spec), controller, fmt, out):
        click.echo(f"wrote {path}")


if __name__ == "__main__":  # pragma: no cover
    main()
