use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use morphgen::error::Error;
use morphgen::output::folder;
use morphgen::params;
use morphgen::scene;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Prints to stdout; a closed pipe (`| head`) is not an error worth a panic.
macro_rules! say {
    ($($t:tt)*) => {{
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

// Counts allocations and peak memory for `morphgen bench`.
#[global_allocator]
static ALLOC: morphgen::alloc::Counting = morphgen::alloc::Counting;

/// Forward simulations of programmable polymers, written as data.
#[derive(Parser)]
#[command(name = "morphgen", about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one scene from a TOML config.
    Run(RunArgs),
    /// Time per sample by scene and preset with its split, throughput, mesh scaling and hot paths.
    Bench(BenchArgs),
    /// Measure each preset's (and each swept knob's) error against `reference` and its cost.
    Fidelity(FidelityArgs),
    /// List scenes with their parameters, units, defaults and ranges.
    Scenes(ScenesArgs),
    /// Generate a dataset from a campaign config into Parquet shards.
    Generate(GenerateArgs),
    /// Merge the folders of a cluster run (generate --shard I/N) into one dataset.
    Merge(MergeArgs),
    /// Re-run one stored sample (report bit-identity, write its pictures and VTU), or K spread rows (--random K: drift per column).
    SpotCheck(SpotCheckArgs),
    /// Counts, failures by reason, parameter coverage and output statistics (--plots: redraw the pictures).
    Inspect(InspectArgs),
    /// Check checksums, schema and completeness.
    Validate(ValidateArgs),
    /// Fit the order law to the measured ink data and compare blocked stress.
    ValidateInks(ValidateInksArgs),
    /// Print a shell completion script (e.g. `morphgen completions bash > ~/.local/share/bash-completion/completions/morphgen`).
    Completions(CompletionsArgs),
}

#[derive(clap::Args)]
struct RunArgs {
    /// Scene config (TOML with `scene = "…"` and its sections; a campaign file goes to `generate`).
    config: PathBuf,
    /// Result folder (default out/<config name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Override a parameter: --set section.key=value (TOML value, e.g. 'material.c="8 K"').
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Accuracy preset (replaces the config's `fidelity`): draft, standard or reference.
    #[arg(long)]
    fidelity: Option<String>,
    /// Most time steps the run may take (all its time loops together).
    #[arg(long, default_value_t = morphgen::budget::DEFAULT_MAX_STEPS)]
    max_steps: u64,
    /// Most wall time the run may take, seconds.
    #[arg(long, default_value_t = morphgen::budget::DEFAULT_MAX_SECONDS)]
    max_seconds: f64,
}

#[derive(clap::Args)]
struct BenchArgs {
    /// Folder of the report (bench.md, bench.json); made new or replaced.
    #[arg(long, default_value = "out/bench")]
    out: PathBuf,
    /// Repeats per measurement (the median is reported).
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Also time the reference preset (slow).
    #[arg(long)]
    reference: bool,
    /// Highest thread count of the throughput test (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Only these scenes (repeatable; default: every scene with a config).
    #[arg(long = "scene")]
    scenes: Vec<String>,
    /// Folder of the scene configs and configs/quickstart.toml.
    #[arg(long, default_value = "configs")]
    configs: PathBuf,
    /// A small run (20 generated samples, meshes refined up to ×2), e.g. for tests.
    #[arg(long)]
    quick: bool,
}

#[derive(clap::Args)]
struct FidelityArgs {
    /// A campaign (samples drawn from its design) or a scene config (one sample).
    config: PathBuf,
    /// Folder of the study (fidelity.md, fidelity.json); made new or replaced.
    #[arg(long)]
    out: PathBuf,
    /// Number of design points of a campaign.
    #[arg(long, default_value_t = 4)]
    samples: u64,
    /// Also run the standard preset with one knob at each value: KEY=V1,V2,… (TOML values).
    #[arg(long = "sweep", value_name = "KEY=V1,V2")]
    sweep: Vec<String>,
}

#[derive(clap::Args)]
struct ScenesArgs {
    /// Only this scene.
    name: Option<String>,
    /// One JSON document (parameters with unit, default and range; presets; the outputs a
    /// campaign can store) instead of the text listing.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct GenerateArgs {
    /// Campaign file (TOML with a [campaign] section).
    campaign: PathBuf,
    /// Dataset folder: new or empty, or the folder to resume, replace (--force) or grow (--extend-to).
    #[arg(long)]
    out: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Compute only cluster shard I of N (shard files k with k mod N = I).
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// Continue an interrupted generation of the same campaign.
    #[arg(long, conflicts_with = "force")]
    resume: bool,
    /// Replace a dataset already in --out.
    #[arg(long)]
    force: bool,
    /// Grow the dataset in --out to N samples: rows N_old…N−1 are added, the first rows stay
    /// byte-identical (designs iid and sobol); killed, --resume finishes it.
    #[arg(long, value_name = "N", conflicts_with_all = ["force", "resume"])]
    extend_to: Option<u64>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(clap::Args)]
struct MergeArgs {
    /// The shard folders, one per task I of N.
    #[arg(required = true, value_name = "SHARD_DIR")]
    shards: Vec<PathBuf>,
    /// New or empty folder for the merged dataset.
    #[arg(long)]
    out: PathBuf,
}

#[derive(clap::Args)]
struct SpotCheckArgs {
    /// Dataset folder (written by `generate` or `merge`).
    dataset: PathBuf,
    /// Re-run the row with this `index`.
    #[arg(long, conflicts_with_all = ["seed", "random"], required_unless_present_any = ["seed", "random"])]
    index: Option<u64>,
    /// Re-run the row with this `seed`.
    #[arg(long, conflicts_with = "random")]
    seed: Option<u64>,
    /// Re-run K rows spread over the dataset (the same K rows every time) and report the
    /// largest absolute and relative difference per column; exit 1 above --tolerance.
    #[arg(long, value_name = "K")]
    random: Option<usize>,
    /// Largest relative difference --random accepts (default 0: bit-identical rows).
    #[arg(long, value_name = "REL", default_value_t = 0.0, requires = "random")]
    tolerance: f64,
    /// Worker threads of --random (default: all cores).
    #[arg(long, requires = "random")]
    threads: Option<usize>,
    /// Where the sample's results go (default out/spot-check/<dataset folder name>-index-<index>,
    /// outside the dataset, which spot-check only reads).
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(clap::Args)]
struct InspectArgs {
    /// Dataset folder (written by `generate` or `merge`).
    dataset: PathBuf,
    /// Also redraw the dataset's pictures (DATASET/plots/) from its shards.
    #[arg(long)]
    plots: bool,
    /// Only the runs that wrote the folder (DATASET/history.jsonl), one a line, and their
    /// failure rate and throughput against the run date (history.png in --out).
    #[arg(long, conflicts_with = "plots")]
    history: bool,
    /// Folder of `--history`'s picture (default out/history/<dataset folder name>, outside
    /// the dataset, which inspect only reads).
    #[arg(long, requires = "history")]
    out: Option<PathBuf>,
}

#[derive(clap::Args)]
struct ValidateArgs {
    /// Dataset folder (written by `generate` or `merge`).
    dataset: PathBuf,
}

#[derive(clap::Args)]
struct ValidateInksArgs {
    /// Folder of the report (fit, curves, pictures).
    #[arg(long, default_value = "out/validate-inks")]
    out: PathBuf,
    /// Folder with the ink CSV files (default: MORPHGEN_INK_DATA, else the copy of
    /// data/inks compiled into the binary).
    #[arg(long)]
    data: Option<PathBuf>,
}

#[derive(clap::Args)]
struct CompletionsArgs {
    /// The shell to complete for.
    shell: clap_complete::Shell,
}

/// `morphgen -V`: the version with the commit, compiler and target it was built from, so a
/// dataset's provenance can be matched to a binary.
fn version_line() -> &'static str {
    // clap keeps the text for the process's life; built once at start.
    Box::leak(morphgen::build_info::Build::this().label().into_boxed_str())
}

fn cli_command() -> clap::Command {
    Cli::command().version(version_line())
}

fn main() -> ExitCode {
    let cli = match Cli::from_arg_matches(&cli_command().get_matches()) {
        Ok(c) => c,
        Err(e) => e.exit(),
    };
    match execute(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// On SIGTERM or SIGINT, one line on how to go on, then exit (128 + the signal). What is
/// on disk is then what a kill leaves: finished shards listed in the manifest, which
/// `--resume` keeps.
fn note_interrupts(out: &std::path::Path, resume_cmd: String) {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else { return };
    let out = out.to_path_buf();
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            let name = if sig == SIGINT { "SIGINT" } else { "SIGTERM" };
            eprintln!(
                "\ninterrupted ({name}): {} keeps every finished shard and is resumable: {resume_cmd}",
                out.display()
            );
            std::process::exit(128 + sig);
        }
    });
}

/// The default worker count: every core.
fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn execute(cmd: Command) -> Result<(), Error> {
    match cmd {
        Command::Run(a) => cmd_run(a),
        Command::Scenes(a) => cmd_scenes(a),
        Command::Bench(a) => cmd_bench(a),
        Command::Fidelity(a) => cmd_fidelity(a),
        Command::Generate(a) => cmd_generate(a),
        Command::Merge(a) => cmd_merge(a),
        Command::SpotCheck(a) => cmd_spot_check(a),
        Command::Inspect(a) => cmd_inspect(a),
        Command::Validate(a) => cmd_validate(a),
        Command::ValidateInks(a) => cmd_validate_inks(a),
        Command::Completions(a) => {
            clap_complete::generate(a.shell, &mut cli_command(), "morphgen", &mut std::io::stdout());
            Ok(())
        }
    }
}

fn cmd_run(args: RunArgs) -> Result<(), Error> {
    let RunArgs { config, out, set, fidelity, max_steps, max_seconds } = args;
    use morphgen::budget;
    if !(1..=budget::MAX_STEPS_LIMIT).contains(&max_steps) {
        return Err(Error::Input(format!(
            "--max-steps: value {max_steps} is out of range; allowed [1, {}]",
            budget::MAX_STEPS_LIMIT
        )));
    }
    if !(max_seconds > 0.0 && max_seconds <= budget::MAX_SECONDS_LIMIT) {
        return Err(Error::Input(format!(
            "--max-seconds: value {max_seconds} is out of range; allowed (0, {:e}]",
            budget::MAX_SECONDS_LIMIT
        )));
    }
    let limits = budget::Limits { max_steps, max_seconds, ..budget::Limits::new("--max-steps", "--max-seconds") };
    let text = folder::read_config(&config)?;
    if let Ok(t) = text.parse::<toml::Table>()
        && t.contains_key("campaign")
    {
        return Err(Error::Input(format!(
            "{}: a campaign file (it has a [campaign] section); run it with `morphgen generate {} --out DIR`",
            config.display(),
            config.display()
        )));
    }
    let level = fidelity
        .map(|f| scene::Fidelity::parse("--fidelity", &toml::Value::String(f)))
        .transpose()
        .map_err(Error::Input)?;
    let scene::Config { scene: sc, params: mut p, level, mut keys } =
        scene::parse_config_full(&text, level).map_err(|e| Error::Input(format!("{}: {e}", config.display())))?;
    let specs = sc.specs();
    for kv in &set {
        let (k, v) =
            kv.split_once('=').ok_or_else(|| Error::Input(format!("--set {kv}: expected section.key=value")))?;
        let item = params::toml_literal(v)
            .ok_or_else(|| Error::Input(format!("--set {kv}: value `{v}` is not a TOML value (quote strings)")))?;
        p.set(&specs, k.trim(), item).map_err(|e| Error::Input(format!("--set: {e}")))?;
        keys.push(k.trim().to_string());
    }
    let fidelity = scene::FidelityUse::new(sc.as_ref(), level, &p, |k| keys.iter().any(|x| x == k));
    if let Some(w) = fidelity.warning() {
        eprintln!("warning: {}: {w}", config.display());
    }
    let out = out.unwrap_or_else(|| folder::default_out(&config));
    scene::plan::check(&p, &limits).map_err(|e| Error::Input(format!("{}: {e}", config.display())))?;
    let t0 = std::time::Instant::now();
    let (result, wall) = match budget::run(limits, || folder::simulate(sc.as_ref(), &p)) {
        (Ok(r), None) => r,
        (Err(e), None) => return Err(e),
        // An overrun is a failed run that says which limit, whatever the scene made of it.
        (r, Some(why)) => {
            let mut out = match r {
                Ok((out, _)) => out,
                Err(_) => scene::SceneOutput::failed(morphgen::fe::stepping::SolveReport::new(0.0)),
            };
            out.report.status =
                morphgen::fe::stepping::Status::Failed(morphgen::fe::stepping::ReasonClass::BudgetExceeded, why);
            (out, t0.elapsed().as_secs_f64())
        }
    };
    folder::write_results(&out, sc.as_ref(), &p, Some(&fidelity), &result, wall, &text)?;
    let status = serde_json::to_string(&result.report.status).unwrap_or_default();
    say!(
        "{}: {} in {:.2} s, {} steps, {} Newton iterations -> {}",
        sc.name(),
        status,
        wall,
        result.report.steps,
        result.report.newton_iterations,
        out.display()
    );
    for (k, v) in &result.scalars {
        say!("  {k} = {v}");
    }
    if result.report.ok() { Ok(()) } else { Err(Error::Failure(format!("simulation failed: {status}"))) }
}

/// The default folder of what a read-only command writes for dataset `dataset`:
/// out/KIND/<dataset folder name>[-label], never inside the dataset itself.
fn outside_default(dataset: &std::path::Path, kind: &str, label: &str) -> PathBuf {
    let name = dataset
        .canonicalize()
        .ok()
        .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "dataset".into());
    let leaf = if label.is_empty() { name } else { format!("{name}-{label}") };
    PathBuf::from("out").join(kind).join(leaf)
}

fn cmd_scenes(args: ScenesArgs) -> Result<(), Error> {
    let ScenesArgs { name, json } = args;
    let all = scene::registry();
    let chosen: Vec<&Box<dyn scene::Scene>> =
        all.iter().filter(|s| name.as_deref().is_none_or(|n| n == s.name())).collect();
    if json && !chosen.is_empty() {
        let doc: Vec<serde_json::Value> = chosen.iter().map(|s| scene::describe_json(s.as_ref())).collect();
        say!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
        return Ok(());
    }
    let mut shown = 0;
    for s in &chosen {
        say!(
            "{}: {}\n{}{}{}",
            s.name(),
            s.about(),
            params::describe(&s.specs()),
            describe_presets(s.as_ref()),
            describe_outputs(s.as_ref())
        );
        shown += 1;
    }
    if shown == 0 {
        let names: Vec<&str> = all.iter().map(|s| s.name()).collect();
        return Err(Error::Input(format!(
            "unknown scene \"{}\"; scenes: {}",
            name.unwrap_or_default(),
            names.join(", ")
        )));
    }
    Ok(())
}

fn cmd_bench(args: BenchArgs) -> Result<(), Error> {
    let BenchArgs { out, repeats, reference, threads, scenes, configs, quick } = args;
    use morphgen::studies::bench;
    folder::check_out(&out, "bench.md")?;
    let names: Vec<&str> = scene::registry().iter().map(|s| s.name()).collect();
    if let Some(bad) = scenes.iter().find(|s| !names.contains(&s.as_str())) {
        return Err(Error::Input(format!("--scene: unknown scene \"{bad}\"; scenes: {}", names.join(", "))));
    }
    if repeats == 0 {
        return Err(Error::Input("--repeats: value 0 is out of range; allowed at least 1".into()));
    }
    let threads = threads.unwrap_or_else(cores);
    let opts = bench::Options { repeats, reference, threads, scenes, configs, quick };
    let report = bench::run(&opts, &mut |m| eprintln!("{m}")).map_err(Error::Failure)?;
    folder::write_folder(&out, "bench.md", |dir| report.write(dir).map_err(Error::Failure))?;
    say!("{}", report.markdown());
    say!("-> {}", out.display());
    Ok(())
}

fn cmd_fidelity(args: FidelityArgs) -> Result<(), Error> {
    let FidelityArgs { config, out, samples, sweep } = args;
    use morphgen::studies::fidelity;
    if samples == 0 {
        return Err(Error::Input("--samples: value 0 is out of range; allowed at least 1".into()));
    }
    let text = folder::read_config(&config)?;
    folder::check_out(&out, "fidelity.md")?;
    let sweeps =
        sweep.iter().map(|s| fidelity::Sweep::parse(s)).collect::<Result<Vec<_>, _>>().map_err(Error::Input)?;
    let (sc, set) =
        fidelity::samples_from(&text, samples).map_err(|e| Error::Input(format!("{}: {e}", config.display())))?;
    // Check every variant's parameters before the first (long) run.
    for v in fidelity::variants(&sweeps) {
        fidelity::params_at(sc.as_ref(), &set[0], &v).map_err(Error::Input)?;
    }
    let study = fidelity::run_study(sc.as_ref(), &set, &sweeps, &mut |m| eprintln!("{m}")).map_err(Error::Failure)?;
    folder::write_folder(&out, "fidelity.md", |dir| study.write(dir).map_err(Error::Failure))?;
    say!("{}", study.markdown());
    say!("-> {}", out.display());
    Ok(())
}

fn cmd_generate(args: GenerateArgs) -> Result<(), Error> {
    let GenerateArgs { campaign, out, threads, shard, resume, force, extend_to, quiet } = args;
    use morphgen::dataset::{campaign::Campaign, generate};
    let text = folder::read_config(&campaign)?;
    let dir = campaign.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
    let c = Campaign::parse_at(&text, Some(dir)).map_err(|e| Error::Input(format!("{}: {e}", campaign.display())))?;
    if let Some(w) = c.fidelity.warning() {
        eprintln!("warning: {}: {w}", campaign.display());
    }
    let shard = match shard {
        None => generate::Shard::WHOLE,
        Some(s) => generate::Shard::parse(&s)
            .ok_or_else(|| Error::Input(format!("--shard {s}: expected I/N with 0 ≤ I < N, e.g. 0/4")))?,
    };
    let cores = cores();
    // Samples are CPU-bound: more workers than a few per core only add load.
    let max_threads = 4 * cores;
    let threads = match threads {
        Some(t) if t == 0 || t > max_threads => {
            return Err(Error::Input(format!(
                "--threads {t}: out of range; allowed 1 to {max_threads} (4 × the {cores} cores here)"
            )));
        }
        Some(t) => t,
        None => cores,
    };
    let resume_cmd = format!(
        "morphgen generate {} --out {} --resume{}",
        campaign.display(),
        out.display(),
        shard.label().map_or(String::new(), |l| format!(" --shard {l}"))
    );
    note_interrupts(&out, resume_cmd);
    let opts = generate::Options { threads, extend_to, shard, resume, force, progress: !quiet };
    let s = generate::generate(&c, &out, &opts)?;
    say!(
        "{}: {} rows ({} computed in {} shards, {} shards reused), {} failed, {:.2} s, {:.1} samples/s, writing {:.1} % -> {}",
        c.scene.name(),
        s.rows_total,
        s.rows_written,
        s.shards_computed,
        s.shards_reused,
        s.failed,
        s.wall_s,
        s.rows_written as f64 / s.wall_s.max(1e-9),
        100.0 * s.write_s / s.wall_s.max(1e-9),
        out.display()
    );
    if let Some((index, wall)) = s.slowest {
        say!(
            "slowest sample: index {index}, {wall:.3} s (re-run it: morphgen spot-check {} --index {index})",
            out.display()
        );
    }
    Ok(())
}

fn cmd_merge(args: MergeArgs) -> Result<(), Error> {
    let MergeArgs { shards, out } = args;
    use morphgen::dataset::merge;
    let s = merge::merge(&shards, &out)?;
    say!(
        "merged {} shard folders (cluster run of {} tasks): {} rows in {} shard files ({} hard-linked, {} copied), {} failed -> {}",
        s.folders,
        s.tasks,
        s.rows,
        s.shard_files,
        s.linked,
        s.copied,
        s.failed,
        out.display()
    );
    Ok(())
}

fn cmd_spot_check(args: SpotCheckArgs) -> Result<(), Error> {
    let SpotCheckArgs { dataset, index, seed, random, tolerance, threads, out } = args;
    use morphgen::dataset::query::{self, Selector};
    if let Some(k) = random {
        return drift_check(&dataset, k, tolerance, threads);
    }
    let sel = match (index, seed) {
        (Some(i), _) => Selector::Index(i),
        (None, Some(s)) => Selector::Seed(s),
        (None, None) => return Err(Error::Input("give --index K or --seed S".into())),
    };
    let label = match &sel {
        Selector::Index(i) => format!("index-{i}"),
        Selector::Seed(s) => format!("seed-{s}"),
    };
    let out = out.unwrap_or_else(|| outside_default(&dataset, "spot-check", &label));
    let r = query::spot_check(&dataset, &sel, &out).map_err(Error::Input)?;
    if r.identical {
        match &r.no_output {
            None => {
                say!("row {}: recomputed bit-identically (status {}); results in {}", r.index, r.status, out.display())
            }
            Some(why) => {
                say!("row {}: recomputed bit-identically (status {}); no results to write: {why}", r.index, r.status)
            }
        }
        Ok(())
    } else {
        Err(Error::Failure(format!("row {}: recomputed row differs in {}", r.index, r.differing.join(", "))))
    }
}

fn drift_check(dataset: &std::path::Path, k: usize, tolerance: f64, threads: Option<usize>) -> Result<(), Error> {
    if k == 0 {
        return Err(Error::Input("--random: value 0 is out of range; allowed at least 1".into()));
    }
    if !(tolerance.is_finite() && tolerance >= 0.0) {
        return Err(Error::Input(format!("--tolerance: value {tolerance} is out of range; allowed [0, ∞) (relative)")));
    }
    let max_threads = 4 * cores();
    let threads = match threads {
        Some(t) if t == 0 || t > max_threads => {
            return Err(Error::Input(format!("--threads {t}: out of range; allowed 1 to {max_threads}")));
        }
        Some(t) => t,
        None => cores(),
    };
    let r = morphgen::dataset::query::drift_check(dataset, k, tolerance, threads).map_err(Error::Input)?;
    say!("re-ran {} rows of {} (indices {:?})", r.indices.len(), dataset.display(), r.indices);
    say!("{}", r.table());
    let bad = r.exceeding();
    if bad.is_empty() {
        // A check that compared no output would pass whatever this build computes.
        if r.ok_rows == 0 {
            let why = if r.indices.is_empty() {
                "the manifest lists no shards".to_string()
            } else {
                format!("the {} rows re-run are all failed rows in the dataset", r.indices.len())
            };
            return Err(Error::Failure(format!(
                "drift check checked nothing: no stored output was compared ({why}); generate the dataset first, or re-run more rows with a larger --random"
            )));
        }
        let what =
            if tolerance == 0.0 { "bit-identical".to_string() } else { format!("within relative {tolerance:e}") };
        say!("drift check passed: every column {what} (wall_time_s excluded)");
        Ok(())
    } else {
        let list: Vec<String> = bad
            .iter()
            .map(|c| format!("{} (max abs {:.3e}, max rel {:.3e})", c.column, c.max_abs, c.max_rel))
            .collect();
        Err(Error::Failure(format!(
            "drift check failed: {} column(s) exceed the relative tolerance {tolerance:e}: {}",
            bad.len(),
            list.join(", ")
        )))
    }
}

fn cmd_inspect(args: InspectArgs) -> Result<(), Error> {
    let InspectArgs { dataset, plots, history, out } = args;
    if history {
        use morphgen::dataset::history;
        morphgen::dataset::query::load_campaign(&dataset).map_err(Error::Input)?;
        let (entries, warnings) = history::read(&dataset).map_err(Error::Input)?;
        for w in warnings {
            eprintln!("warning: {w}");
        }
        if entries.is_empty() {
            say!("{}: no {} (written by runs of morphgen newer than this folder)", dataset.display(), history::FILE);
        } else {
            say!("{}", history::table(&entries));
            let out = out.unwrap_or_else(|| outside_default(&dataset, "history", ""));
            std::fs::create_dir_all(&out)
                .map_err(|e| Error::Input(format!("--out {}: cannot create the folder: {e}", out.display())))?;
            if let Some(p) = history::draw(&out, &entries).map_err(Error::Failure)? {
                say!("{}: {}", out.join(&p.file).display(), p.caption);
            }
        }
        return Ok(());
    }
    say!("{}", inspect_report(&dataset)?);
    if plots {
        let pictures = morphgen::dataset::query::redraw_pictures(&dataset).map_err(Error::Failure)?;
        say!("pictures ({}):", pictures.len());
        for p in &pictures {
            say!("  {}", dataset.join(&p.file).display());
        }
    }
    Ok(())
}

#[cfg(feature = "query")]
fn inspect_report(dataset: &std::path::Path) -> Result<String, Error> {
    morphgen::dataset::query::inspect(dataset).map_err(Error::Input)
}

#[cfg(not(feature = "query"))]
fn inspect_report(dataset: &std::path::Path) -> Result<String, Error> {
    // The folder is checked first, so a wrong path is reported as such.
    morphgen::dataset::query::load_campaign(dataset).map_err(Error::Input)?;
    Err(Error::Input(format!(
        "inspect {}: this morphgen was built without the cargo feature `query` (polars), which inspect's report \
         needs; rebuild with default features (cargo build --release) or use `inspect --history`, `validate` \
         and `spot-check`, which work without it",
        dataset.display()
    )))
}

fn cmd_validate(args: ValidateArgs) -> Result<(), Error> {
    let ValidateArgs { dataset } = args;
    let problems = morphgen::dataset::query::validate(&dataset).map_err(Error::Input)?;
    if problems.is_empty() {
        say!("{}: valid (checksums, schema, completeness)", dataset.display());
        Ok(())
    } else {
        Err(Error::Failure(format!("{} problem(s):\n  {}", problems.len(), problems.join("\n  "))))
    }
}

fn cmd_validate_inks(args: ValidateInksArgs) -> Result<(), Error> {
    let ValidateInksArgs { out, data } = args;
    let source = morphgen::studies::inks::InkSource::resolve(data);
    let rep = morphgen::studies::inks::write_report(&source, &out).map_err(Error::Input)?;
    say!("{}", serde_json::to_string_pretty(&rep).unwrap_or_default());
    Ok(())
}

/// The outputs a campaign of the scene can store (`[outputs]`), for `morphgen scenes`.
fn describe_outputs(s: &dyn scene::Scene) -> String {
    let d = s.outputs();
    if d.scalars.is_empty() && d.curves.is_empty() {
        return "  outputs             none (the scene cannot be used in a campaign)\n".into();
    }
    let unit = |n: &str| morphgen::scene::units::of(n).map_or(String::new(), |u| format!(" [{u}]"));
    let scalars: Vec<String> = d.scalars.iter().map(|n| format!("{n}{}", unit(n))).collect();
    let mut out = format!("  outputs.scalars     {}\n", scalars.join(", "));
    for (c, cols) in &d.curves {
        let cols: Vec<String> = cols.iter().map(|n| format!("{n}{}", unit(n))).collect();
        out.push_str(&format!("  outputs.curves      {c}: {}\n", cols.join(", ")));
    }
    for a in s.arrays() {
        out.push_str(&format!("  outputs.arrays      {} [{}] over ({}): {}\n", a.name, a.unit, a.axes, a.doc));
    }
    out
}

/// The knobs each preset sets and the headline output, for `morphgen scenes`.
fn describe_presets(s: &dyn scene::Scene) -> String {
    let mut out = String::new();
    for level in scene::Fidelity::ALL {
        let knobs: Vec<String> = s.preset(level).iter().map(|(k, v)| format!("{k}={v}")).collect();
        let knobs = if knobs.is_empty() { "the defaults above".to_string() } else { knobs.join(", ") };
        out.push_str(&format!("  fidelity {:<10} {knobs}\n", level.name()));
    }
    let headline = match s.headline() {
        scene::Headline::Scalar(n) => n.to_string(),
        scene::Headline::Curve(c) => format!("curve {c}"),
    };
    out.push_str(&format!("  headline output     {headline}\n"));
    out
}

#[cfg(test)]
mod tests {
    /// Every command and every argument says what it is for in `--help`.
    #[test]
    fn every_argument_has_help() {
        let cmd = super::cli_command();
        let mut missing = Vec::new();
        for sub in cmd.get_subcommands() {
            if sub.get_about().is_none() {
                missing.push(sub.get_name().to_string());
            }
            for a in sub.get_arguments() {
                let id = a.get_id().as_str();
                if id != "help" && id != "version" && a.get_help().is_none() {
                    missing.push(format!("{} {id}", sub.get_name()));
                }
            }
        }
        assert!(missing.is_empty(), "without help: {missing:?}");
    }
}
