//! `taskframe run FILE` and `run --replay REPORT ID`: simulate a task (a
//! `.task`, compiled now, or a compiled artifact) and judge it; stream the
//! trace CSV, keep a decimated copy for the plot; exit 0 pass, 1 fail.

use super::{Color, Format, Usage, WriteError, fail, write};
use crate::diagnostic;
use crate::driver::{self, Override, PrepareError};
use crate::model::artifact::CompiledTask;
use crate::model::outcome::ExitStatus;
use crate::model::text::escape_controls;
use crate::sim;
use clap::Args;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Args)]
pub(super) struct RunArgs {
    /// The task file or artifact; with `--replay`, the case id (a unique prefix will do).
    #[arg(value_name = "FILE|CASE_ID")]
    file: PathBuf,
    /// Re-run one case of a batch report bit for bit: `run --replay r.json 3f9c…`.
    #[arg(long, value_name = "REPORT.json")]
    replay: Option<PathBuf>,
    /// Seed of the sensor noise (runs are deterministic for a seed; default 0).
    #[arg(long)]
    seed: Option<u64>,
    /// The task to run when the file declares several.
    #[arg(long)]
    task: Option<String>,
    /// Write the trace here (atomically): CSV, or MCAP when the name ends in `.mcap`.
    #[arg(long)]
    trace: Option<PathBuf>,
    /// What an MCAP trace holds: JSON messages with JSON schemas (Foxglove), or
    /// ROS 2 messages in CDR (`ros2 bag play`).
    #[arg(long, value_enum, default_value = "json")]
    trace_profile: TraceProfile,
    /// Write force and position plots per axis here as SVG (atomically).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Override a parameter by its path, with the file's units: `--set environment.hole.friction=0.4`.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<Override>,
    /// Give up after this many seconds of wall clock (`inf` for no limit).
    #[arg(long, value_name = "SECONDS", default_value_t = sim::DEFAULT_WALL_LIMIT)]
    timeout: f64,
    /// Stop after this much simulated time (default: the phases' timeouts + 1 s).
    #[arg(long, value_name = "SECONDS")]
    max_time: Option<f64>,
    /// Refuse a run that would take more plant steps than this.
    #[arg(long, value_name = "N", default_value_t = sim::DEFAULT_MAX_STEPS, value_parser = super::steps)]
    max_steps: u64,
    /// Simulate what `export --target TARGET` hands the robot: the target's
    /// own law, with the parameters read back from the exported files, on a
    /// position-servoed robot (docs/targets.md).
    #[arg(long = "as", value_enum, value_name = "TARGET")]
    as_target: Option<super::ExportTarget>,
    #[arg(long, value_enum, default_value = "human")]
    format: Format,
    #[arg(long, value_enum, default_value = "auto")]
    color: Color,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum TraceProfile {
    Json,
    Ros2,
}

/// Where a run's outputs go, and the limits on its work.
struct Outputs {
    trace: Option<PathBuf>,
    profile: crate::mcap::Profile,
    plot: Option<PathBuf>,
    format: Format,
    /// Wall-clock limit \[s\].
    timeout: f64,
    max_steps: u64,
    /// Simulated-time limit \[s\] (None: the task's).
    max_time: Option<f64>,
}

impl Outputs {
    /// The files asked for, by flag.
    fn files(&self) -> Vec<(&'static str, &Path)> {
        [("--trace", &self.trace), ("--plot", &self.plot)]
            .into_iter()
            .filter_map(|(flag, p)| p.as_deref().map(|p| (flag, p)))
            .collect()
    }
}

pub(super) fn run(a: RunArgs) -> ExitCode {
    let color = a.color.enabled();
    if a.timeout.is_nan() || a.timeout <= 0.0 {
        return fail(&Usage(
            "--timeout takes a positive number of seconds (`inf` for no limit)".into(),
        ));
    }
    if a.max_time.is_some_and(|t| !t.is_finite() || t <= 0.0) {
        return fail(&Usage(
            "--max-time takes a positive, finite number of seconds".into(),
        ));
    }
    let out = Outputs {
        trace: a.trace,
        profile: match a.trace_profile {
            TraceProfile::Json => crate::mcap::Profile::Json,
            TraceProfile::Ros2 => crate::mcap::Profile::Ros2,
        },
        plot: a.plot,
        format: a.format,
        timeout: a.timeout,
        max_steps: a.max_steps,
        max_time: a.max_time,
    };
    if let Err(e) = crate::files::check_outputs(&out.files())
        .and_then(|()| crate::files::refuse_inputs(&out.files(), &[a.file.as_path()]))
    {
        return fail(&e);
    }
    match a.replay {
        Some(_)
            if a.seed.is_some() || a.task.is_some() || !a.set.is_empty() || a.max_time.is_some() =>
        {
            fail(&Usage(
                "--replay takes the case's seed, task, overrides and --max-time from the report: drop --seed, --task, --set and --max-time".into(),
            ))
        }
        Some(_) if a.as_target.is_some() => fail(&Usage(
            "--replay re-runs a batch case under the law it ran with (the report's `as`): drop --as".into(),
        )),
        Some(report) => replay(&report, &a.file.to_string_lossy(), &out, color),
        None if a.as_target.is_some() => {
            let target = a.as_target.map(|t| t.target()).unwrap_or(crate::export::Target::Urscript);
            run_as(&a.file, target, a.task.as_deref(), &a.set, a.seed.unwrap_or(0), &out, color)
        }
        None => match artifact(&a.file, a.task.as_deref(), &a.set, color) {
            Ok(artifact) => {
                // the robot description is an input too
                let named = driver::named_inputs(&a.file.to_string_lossy(), &artifact);
                if let Err(e) = crate::files::refuse_inputs(&out.files(), &named) {
                    return fail(&e);
                }
                simulate(&a.file, &artifact, None, a.seed.unwrap_or(0), &out)
            }
            Err(code) => code,
        },
    }
}

/// The artifact to run: a compiled JSON artifact as is, or a `.task` compiled
/// now (its diagnostics rendered; predictive errors noted, not fatal).
fn artifact(
    path: &Path,
    task: Option<&str>,
    set: &[Override],
    color: bool,
) -> Result<CompiledTask, ExitCode> {
    let bytes = crate::files::read_input(path, crate::files::Input::Given).map_err(|error| {
        fail(&driver::ReadError {
            path: path.display().to_string(),
            error,
        })
    })?;
    if driver::is_artifact(path, &bytes) {
        if !set.is_empty() {
            return Err(fail(&Usage(format!(
                "{}: --set needs a .task file (an artifact's values are already compiled)",
                path.display()
            ))));
        }
        return driver::load_artifact(&path.display().to_string(), &bytes).map_err(|e| fail(&e));
    }
    let file = crate::source::SourceFile::from_bytes(path.display().to_string(), &bytes);
    let mut stderr = std::io::stderr().lock();
    let mut render = |file: &crate::source::SourceFile, diags: &[diagnostic::Diagnostic]| {
        for d in diags {
            let _ = writeln!(stderr, "{}\n", diagnostic::render(file, d, color));
        }
    };
    match driver::prepare(&file, task, set) {
        Ok(p) => {
            render(&p.file, &p.diagnostics);
            if p.predicts_failure() {
                eprintln!("note: lint predicts that this task fails; simulating it anyway");
            }
            Ok(p.artifact)
        }
        Err(PrepareError::Structural { file, diagnostics }) => {
            render(&file, &diagnostics);
            Err(ExitCode::from(2))
        }
        Err(PrepareError::Override(e)) => Err(fail(&Usage(format!("--set: {e}")))),
        Err(e) => Err(fail(&e)),
    }
}

/// `run FILE --as TARGET`: export the task (its diagnostics rendered; a
/// refused export exits 1), read the files back and simulate the target's law.
fn run_as(
    path: &Path,
    target: crate::export::Target,
    task: Option<&str>,
    set: &[Override],
    seed: u64,
    out: &Outputs,
    color: bool,
) -> ExitCode {
    let file = match driver::read(path) {
        Ok(f) => f,
        Err(e) => return fail(&e),
    };
    if driver::is_artifact(path, file.text.as_bytes()) {
        return fail(&Usage(format!(
            "{}: --as exports the task first, so it needs the .task file, not a compiled artifact",
            path.display()
        )));
    }
    let ex = match driver::export(&file, task, set, target, &crate::export::Options::default()) {
        Ok(ex) => ex,
        Err(PrepareError::Override(e)) => return fail(&Usage(format!("--set: {e}"))),
        Err(e) => return fail(&e),
    };
    if let Err(e) = crate::files::refuse_inputs(&out.files(), &ex.inputs) {
        return fail(&e);
    }
    {
        let mut stderr = std::io::stderr().lock();
        for d in &ex.diagnostics {
            let _ = writeln!(stderr, "{}\n", diagnostic::render(&ex.file, d, color));
        }
    }
    if ex.refused() {
        eprintln!(
            "error: `{}` does not export to {}, so there is nothing to run as it",
            escape_controls(&path.display().to_string()),
            target.name()
        );
        return ExitCode::from(1);
    }
    match driver::target_program(&ex, target) {
        Ok((artifact, program)) => {
            eprintln!(
                "running as {}: {} Hz, servo {} Hz, delay {} ms",
                target.name(),
                crate::model::text::fmt_num(program.robot.rate_hz),
                crate::model::text::fmt_num(program.robot.servo_hz),
                crate::model::text::fmt_num(program.robot.delay * 1e3)
            );
            simulate(path, &artifact, Some(&program), seed, out)
        }
        Err(e) => {
            eprintln!(
                "error: {}",
                escape_controls(&format!("{}: {e}", path.display()))
            );
            ExitCode::from(2)
        }
    }
}

/// Simulate (taskframe's own law, or a target's program), stream the
/// outputs, print the verdict.
fn simulate(
    path: &Path,
    artifact: &CompiledTask,
    program: Option<&crate::model::target::TargetProgram>,
    seed: u64,
    out: &Outputs,
) -> ExitCode {
    let mcap = out.trace.as_ref().is_some_and(|p| {
        p.extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
    });
    let mut file = match &out.trace {
        Some(p) => match crate::files::AtomicFile::create(p) {
            Ok(f) => Some(f),
            Err(e) => return fail(&WriteError::new(p, e)),
        },
        None => None,
    };
    // the writers borrow the file until the run is over
    let (mut run, wall_s, sink_error, kept) = {
        // the trace streams to one of the two writers; nothing else keeps it
        let mut csv = sim::Csv::new(artifact);
        let mut sink_error: Option<String> = None;
        let mut mcap_trace = None;
        let mut csv_out = None;
        if let (Some(f), Some(p)) = (file.as_mut(), &out.trace) {
            if mcap {
                match crate::mcap::McapTrace::new(f.writer(), artifact, out.profile) {
                    Ok(m) => mcap_trace = Some(m),
                    Err(e) => {
                        return fail(&WriteError::new(p, std::io::Error::other(e.to_string())));
                    }
                }
            } else {
                let w = f.writer();
                if let Err(e) = csv.header(w) {
                    return fail(&WriteError::new(p, e));
                }
                csv_out = Some(w);
            }
        }
        // the plot keeps a decimated copy (at most 4,096 samples)
        let mut kept = out.plot.as_ref().map(|_| sim::Decimator::new(4096));
        let wall = std::time::Instant::now();
        let opts = sim::Options {
            seed,
            deadline: sim::deadline_after(wall, out.timeout),
            max_steps: Some(out.max_steps),
            max_time: out.max_time,
            ..sim::Options::default()
        };
        let mut sink = |s: &sim::Sample| {
            if sink_error.is_none() {
                if let Some(w) = csv_out.as_mut()
                    && let Err(e) = csv.row(*w, s)
                {
                    sink_error = Some(e.to_string());
                }
                if let Some(m) = mcap_trace.as_mut()
                    && let Err(e) = m.push(s)
                {
                    sink_error = Some(e.to_string());
                }
            }
            if let Some(k) = kept.as_mut() {
                k.push(s);
            }
        };
        let run = match program {
            Some(p) => driver::simulate_target(artifact, p, &opts, &mut sink),
            None => driver::simulate(artifact, &opts, &mut sink),
        };
        let run = match run {
            Ok(r) => r,
            Err(e) => {
                eprintln!(
                    "error: {}",
                    escape_controls(&format!("{}: {e}", path.display()))
                );
                return ExitCode::from(e.exit_code());
            }
        };
        let wall_s = wall.elapsed().as_secs_f64();
        // a trace not finished (a write failed) is dropped with its temporary file
        if let Some(m) = mcap_trace
            && sink_error.is_none()
            && let Err(e) = m.finish(&run.trace.events, &run.trace.ending, run.trace.sim_time)
        {
            sink_error = Some(e.to_string());
        }
        (run, wall_s, sink_error, kept)
    };
    if let (Some(f), Some(p)) = (file, &out.trace) {
        if let Some(e) = sink_error {
            return fail(&WriteError::new(p, std::io::Error::other(e)));
        }
        if let Err(e) = f.commit() {
            return fail(&WriteError::new(p, e));
        }
    }
    if let Some(p) = &out.plot {
        run.trace.samples = kept.map(sim::Decimator::into_samples).unwrap_or_default();
        let svg = match sim::plot::svg(&run.trace, artifact) {
            Ok(s) => s,
            Err(e) => return fail(&e),
        };
        if let Err(e) = write(p, svg.as_bytes()) {
            return fail(&e);
        }
    }
    let v = &run.verdict;
    match out.format {
        Format::Json => {
            let mut j = serde_json::to_value(v).unwrap_or_default();
            j["wall_time_s"] = serde_json::json!(wall_s);
            if let Some(r) = &run.trace.release {
                j["release"] = serde_json::to_value(r).unwrap_or_default();
            }
            println!("{}", serde_json::to_string_pretty(&j).unwrap_or_default());
        }
        Format::Human => {
            print!("{}", escape_controls(&sim::verdict::table(v, wall_s)));
            if let Some(r) = &run.trace.release {
                let n = crate::model::text::fmt_num;
                let ended = if r.let_go {
                    format!("each pushed axis read at most {}", n(r.threshold))
                } else {
                    format!(
                        "the {} s wait ran out above {}",
                        n(r.settle),
                        n(r.threshold)
                    )
                };
                println!(
                    "  release after `done`: the wrench ramped to zero over {} s; force control ended {} s later ({ended}): |f| {} N at done, {} N at most, {} N at the ramp's end, {} N at the end",
                    n(r.duration),
                    n(r.time),
                    n(r.force_at_done),
                    n(r.peak),
                    n(r.force_at_ramp_end),
                    n(r.force_at_switch)
                );
            }
        }
    }
    ExitCode::from(v.outcome.exit_code())
}

/// `run --replay REPORT ID`: the case's file (checked against its id), task,
/// seed and overrides from the report, then exactly `run`.
fn replay(report: &Path, id: &str, out: &Outputs, color: bool) -> ExitCode {
    let r = match crate::batch::BatchReport::read(report) {
        Ok(r) => r,
        Err(e) => return fail(&e),
    };
    let rec = match r.find(id) {
        Ok(c) => c,
        Err(e) => return fail(&e),
    };
    // the seed is derived, not trusted: a batch gives case `id` the seed
    // run_seed(master, id), so an edited seed would replay another run
    let derived = crate::batch::expected_seed(r.master_seed, &rec.id, rec.run_seed);
    if rec.seed != derived {
        return fail(&Usage(format!(
            "{}: case {} records seed {}, but the batch gives it {derived}: the report was edited",
            report.display(),
            rec.id,
            rec.seed
        )));
    }
    // the batch's simulated-time limit, as the case ran
    let out = &Outputs {
        max_time: r.max_time_s,
        trace: out.trace.clone(),
        profile: out.profile,
        plot: out.plot.clone(),
        format: out.format,
        timeout: out.timeout,
        max_steps: out.max_steps,
    };
    // the task file where the batch ran, from wherever this is
    let file = r.locate(&rec.file, report);
    let case = match crate::batch::Case::from_record(rec, &file) {
        Ok(c) => c,
        Err(e) => return fail(&e),
    };
    eprintln!(
        "replaying case {}: {}",
        escape_controls(&rec.id),
        escape_controls(&rec.run_command)
    );
    if let Some(target) = rec.law {
        return run_as(
            &file,
            target,
            Some(&rec.task),
            &case.overrides,
            rec.seed,
            out,
            color,
        );
    }
    match artifact(&file, Some(&rec.task), &case.overrides, color) {
        Ok(artifact) => simulate(&file, &artifact, None, rec.seed, out),
        Err(code) => code,
    }
}
