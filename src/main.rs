use clap::{Parser, Subcommand};
use morphgen::params;
use morphgen::run::{self, RunError};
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

/// Forward simulations of programmable polymers, written as data.
#[derive(Parser)]
#[command(name = "morphgen", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one scene from a TOML config.
    Run {
        config: PathBuf,
        /// Result folder (default out/<config name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a parameter: --set section.key=value (TOML value, e.g. 'material.c="8 K"').
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// List scenes with their parameters, units, defaults and ranges.
    Scenes {
        /// Only this scene.
        name: Option<String>,
    },
    /// Fit the order law to the measured ink data and compare blocked stress.
    ValidateInks {
        #[arg(long, default_value = "out/validate-inks")]
        out: PathBuf,
        /// Folder of the lewis-lce-inks data.
        #[arg(long)]
        data: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match execute(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(RunError::Input(m)) => {
            eprintln!("error: {m}");
            ExitCode::from(2)
        }
        Err(RunError::Failure(m)) => {
            eprintln!("error: {m}");
            ExitCode::from(1)
        }
    }
}

fn execute(cmd: Command) -> Result<(), RunError> {
    match cmd {
        Command::Run { config, out, set } => {
            let text = run::read_config(&config)?;
            let (sc, mut p) =
                scene::parse_config(&text).map_err(|e| RunError::Input(format!("{}: {e}", config.display())))?;
            let specs = sc.specs();
            for kv in &set {
                let (k, v) = kv
                    .split_once('=')
                    .ok_or_else(|| RunError::Input(format!("--set {kv}: expected section.key=value")))?;
                let item: toml::Value =
                    format!("v = {v}").parse::<toml::Table>().ok().and_then(|mut t| t.remove("v")).ok_or_else(
                        || RunError::Input(format!("--set {kv}: value `{v}` is not a TOML value (quote strings)")),
                    )?;
                p.set(&specs, k.trim(), item).map_err(|e| RunError::Input(format!("--set: {e}")))?;
            }
            let out = out.unwrap_or_else(|| run::default_out(&config));
            let (result, wall) = run::simulate(sc.as_ref(), &p)?;
            run::write_results(&out, sc.as_ref(), &p, &result, wall, &text)?;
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
            if result.report.ok() { Ok(()) } else { Err(RunError::Failure(format!("simulation failed: {status}"))) }
        }
        Command::Scenes { name } => {
            let all = scene::registry();
            let mut shown = 0;
            for s in all.iter().filter(|s| name.as_deref().is_none_or(|n| n == s.name())) {
                say!("{}: {}\n{}", s.name(), s.about(), params::describe(&s.specs()));
                shown += 1;
            }
            if shown == 0 {
                let names: Vec<&str> = all.iter().map(|s| s.name()).collect();
                return Err(RunError::Input(format!(
                    "unknown scene \"{}\"; scenes: {}",
                    name.unwrap_or_default(),
                    names.join(", ")
                )));
            }
            Ok(())
        }
        Command::ValidateInks { out, data } => {
            let data = data.unwrap_or_else(morphgen::validation::inks::default_data_dir);
            let rep = morphgen::validation::inks::write_report(&data, &out).map_err(RunError::Input)?;
            say!("{}", serde_json::to_string_pretty(&rep).unwrap_or_default());
            Ok(())
        }
    }
}
