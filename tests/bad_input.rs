//! Bad input, table-driven: malformed scene configs, campaigns and command lines each
//! exit with code 2 and the exact `error: ...` line pinned here, so a message that stops
//! naming the key, the value or the allowed range fails the test. `{D}` in a case stands
//! for its scratch folder (config files are written there as `c.toml`).

mod common;

use std::path::PathBuf;
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    common::scratch("bad", name)
}

/// A minimal valid campaign; cases break one thing in it.
const CAMPAIGN: &str = r#"
[campaign]
scene = "lce_strip"
samples = 4
seed = 1
design = "lhs"

[sample."material.t_ni"]
dist = "uniform"
low = "60 degC"
high = "100 degC"

[outputs]
scalars = ["lambda_par_end"]
"#;

struct Case {
    name: &'static str,
    /// Written as {D}/c.toml when not empty.
    config: String,
    args: Vec<&'static str>,
    /// The first line of stderr, exactly (or its first lines, for a multi-line message).
    expected: &'static str,
}

fn scene_cfg(name: &'static str, config: &str, expected: &'static str) -> Case {
    Case { name, config: config.to_string(), args: vec!["run", "{D}/c.toml", "--out", "{D}/out"], expected }
}

fn set(name: &'static str, config: &str, kv: &'static str, expected: &'static str) -> Case {
    Case {
        name,
        config: config.to_string(),
        args: vec!["run", "{D}/c.toml", "--out", "{D}/out", "--set", kv],
        expected,
    }
}

fn campaign(name: &'static str, from: &str, to: &str, expected: &'static str) -> Case {
    assert!(CAMPAIGN.contains(from), "{name}: campaign lacks {from:?}");
    Case {
        name,
        config: CAMPAIGN.replacen(from, to, 1),
        args: vec!["generate", "{D}/c.toml", "--out", "{D}/out", "--quiet"],
        expected,
    }
}

fn cli(name: &'static str, config: &str, args: &[&'static str], expected: &'static str) -> Case {
    Case { name, config: config.to_string(), args: args.to_vec(), expected }
}

/// The --threads refusal names the bound, which depends on this machine's cores.
fn threads_error(t: &str) -> &'static str {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let m = format!("error: --threads {t}: out of range; allowed 1 to {} (4 × the {cores} cores here)", 4 * cores);
    Box::leak(m.into_boxed_str())
}

const HINGE: &str = "scene = \"lce_hinge\"\n";
const STRIP: &str = "scene = \"lce_strip\"\n";

fn cases() -> Vec<Case> {
    vec![
        // Scene configs (morphgen run).
        scene_cfg(
            "unknown key",
            &format!("{STRIP}[material]\nqq = 1\n"),
            "error: {D}/c.toml: unknown key `material.qq`; keys of [material]: q0, t_ni, c, director",
        ),
        scene_cfg(
            "unknown section",
            &format!("{STRIP}[laser]\nspeed = \"1 mm/s\"\n"),
            "error: {D}/c.toml: unknown section [laser]; allowed sections: material, heating, output",
        ),
        scene_cfg(
            "wrong type: string for a number",
            &format!("{STRIP}[material]\nq0 = \"high\"\n"),
            "error: {D}/c.toml: key `material.q0`: expected a number, found string `\"high\"`; allowed [0, 0.999]",
        ),
        scene_cfg(
            "wrong type: float for an integer",
            &format!("{HINGE}[mesh]\ncells_x = 2.5\n"),
            "error: {D}/c.toml: key `mesh.cells_x`: expected an integer, found float `2.5`; allowed integer in [1, 4096]",
        ),
        scene_cfg(
            "wrong type: string for a flag",
            &format!("{HINGE}[output]\nfields = \"yes\"\n"),
            "error: {D}/c.toml: key `output.fields`: expected true or false, found string `\"yes\"`",
        ),
        scene_cfg(
            "wrong type: number for a list",
            &format!("{HINGE}[output]\nsnapshot_ratios = 1.2\n"),
            "error: {D}/c.toml: key `output.snapshot_ratios`: expected a list, found float `1.2`; allowed list of [0, 100]",
        ),
        scene_cfg(
            "wrong type: number for a choice",
            &format!("{HINGE}[heating]\nmode = 1\n"),
            "error: {D}/c.toml: key `heating.mode`: expected a string, found integer `1`; allowed one of conduction, uniform",
        ),
        scene_cfg(
            "missing unit",
            &format!("{STRIP}[material]\nc = 10\n"),
            "error: {D}/c.toml: key `material.c`: value 10 has no unit; write it as a string with a unit, e.g. \"10 K\" (accepted: K, degC, °C, C); allowed (0, 1000) K",
        ),
        scene_cfg(
            "unknown unit",
            &format!("{STRIP}[material]\nc = \"10 furlong\"\n"),
            "error: {D}/c.toml: key `material.c`: unknown unit \"furlong\" in \"10 furlong\" (accepted: K, degC, °C, C); allowed (0, 1000) K",
        ),
        scene_cfg(
            "no number",
            &format!("{STRIP}[material]\nc = \"ten K\"\n"),
            "error: {D}/c.toml: key `material.c`: \"ten K\" does not start with a number; allowed (0, 1000) K",
        ),
        scene_cfg(
            "wrong dimension",
            &format!("{HINGE}[geometry]\nthickness = \"0.25 K\"\n"),
            "error: {D}/c.toml: key `geometry.thickness`: unknown unit \"K\" in \"0.25 K\" (accepted: m, cm, mm, um, µm); allowed (0, 1) m",
        ),
        scene_cfg(
            "out of range: closed bound",
            &format!("{STRIP}[material]\nq0 = 0.9995\n"),
            "error: {D}/c.toml: key `material.q0`: value 0.9995 is out of range; allowed [0, 0.999]",
        ),
        scene_cfg(
            "out of range: open bound",
            &format!("{STRIP}[material]\nc = \"0 K\"\n"),
            "error: {D}/c.toml: key `material.c`: value \"0 K\" is out of range; allowed (0, 1000) K",
        ),
        scene_cfg(
            "out of range: absolute temperature",
            &format!("{STRIP}[heating]\nt_end = \"0 K\"\n"),
            "error: {D}/c.toml: key `heating.t_end`: value \"0 K\" is out of range; allowed [-100, 400] degC",
        ),
        scene_cfg(
            "out of range: integer",
            &format!("{HINGE}[mesh]\ncells_x = 5000\n"),
            "error: {D}/c.toml: key `mesh.cells_x`: value 5000 is out of range; allowed integer in [1, 4096]",
        ),
        scene_cfg(
            "out of range: list entry",
            "scene = \"photo_point\"\n[exposure]\nintensities = [\"50 W/m2\", \"-1 W/m2\"]\n",
            "error: {D}/c.toml: key `exposure.intensities`: value \"-1 W/m2\" is out of range; allowed list of (0, 1000000) W/m2",
        ),
        scene_cfg(
            "not a choice",
            &format!("{HINGE}[heating]\nmode = \"radiation\"\n"),
            "error: {D}/c.toml: key `heating.mode`: value \"radiation\" is not allowed; allowed one of conduction, uniform",
        ),
        scene_cfg(
            "empty pattern",
            "scene = \"lce_beam\"\n[design]\npattern = []\n",
            "error: {D}/c.toml: key `design.pattern`: the list is empty; allowed list of 2-letter strings over \"xyp\"",
        ),
        scene_cfg(
            "unknown scene",
            "scene = \"lce_blob\"\n",
            "error: {D}/c.toml: key `scene`: unknown scene \"lce_blob\"; scenes: lce_strip, lce_strip_crosslink, lce_hinge, lce_beam, lce_crosslink_beam, lce_voxel_beam, photo_point, photo_cure, photo_cantilever, photo_tension, photo_optimize",
        ),
        scene_cfg(
            "scene not a string",
            "scene = 3\n",
            "error: {D}/c.toml: key `scene`: expected a scene name string, found integer `3`; scenes: lce_strip, lce_strip_crosslink, lce_hinge, lce_beam, lce_crosslink_beam, lce_voxel_beam, photo_point, photo_cure, photo_cantilever, photo_tension, photo_optimize",
        ),
        scene_cfg(
            "missing scene",
            "[material]\nq0 = 0.3\n",
            "error: {D}/c.toml: missing key `scene` (the scene name; see `morphgen scenes`)",
        ),
        scene_cfg(
            "invalid TOML",
            "scene = \"lce_strip\"\n[material\n",
            "error: {D}/c.toml: invalid TOML at line 2, column 10 (`[material`): unclosed table, expected `]`",
        ),
        scene_cfg(
            "invalid TOML names the line of the key",
            "scene = \"lce_strip\"\n[material]\nq0 = = 0.3\n",
            "error: {D}/c.toml: invalid TOML at line 3, column 6 (`q0 = = 0.3`): extra `=`, expected nothing",
        ),
        // --set overrides.
        set("--set without =", STRIP, "material.c", "error: --set material.c: expected section.key=value"),
        set(
            "--set value not TOML",
            STRIP,
            "material.c=8 K",
            "error: --set material.c=8 K: value `8 K` is not a TOML value (quote strings)",
        ),
        set(
            "--set unknown key",
            STRIP,
            "material.zz=1",
            "error: --set: unknown key `material.zz`; keys of [material]: q0, t_ni, c, director",
        ),
        set(
            "--set out of range",
            STRIP,
            "material.q0=1.5",
            "error: --set: key `material.q0`: value 1.5 is out of range; allowed [0, 0.999]",
        ),
        set(
            "--set missing unit",
            STRIP,
            "material.c=8",
            "error: --set: key `material.c`: value 8 has no unit; write it as a string with a unit, e.g. \"8 K\" (accepted: K, degC, °C, C); allowed (0, 1000) K",
        ),
        // Paths.
        cli(
            "unreadable config path",
            "",
            &["run", "/nonexistent/morphgen/x.toml"],
            "error: cannot read config /nonexistent/morphgen/x.toml: No such file or directory (os error 2)",
        ),
        cli(
            "config path is a folder",
            "",
            &["run", "{D}"],
            "error: cannot read config {D}: Is a directory (os error 21)",
        ),
        cli(
            "run --out below a regular file",
            STRIP,
            &["run", "{D}/c.toml", "--out", "{D}/c.toml/sub"],
            "error: --out {D}/c.toml/sub: cannot create the parent folder: File exists (os error 17)",
        ),
        cli(
            "scenes: unknown scene",
            "",
            &["scenes", "lce_blob"],
            "error: unknown scene \"lce_blob\"; scenes: lce_strip, lce_strip_crosslink, lce_hinge, lce_beam, lce_crosslink_beam, lce_voxel_beam, photo_point, photo_cure, photo_cantilever, photo_tension, photo_optimize",
        ),
        // Campaigns (morphgen generate).
        campaign(
            "campaign: inverted bounds",
            "low = \"60 degC\"\nhigh = \"100 degC\"",
            "low = \"100 degC\"\nhigh = \"60 degC\"",
            "error: {D}/c.toml: key `sample.\"material.t_ni\"`: inverted bounds low = 100 degC ≥ high = 60 degC; allowed low < high within [-100, 400] degC",
        ),
        campaign(
            "campaign: equal bounds",
            "high = \"100 degC\"",
            "high = \"60 degC\"",
            "error: {D}/c.toml: key `sample.\"material.t_ni\"`: inverted bounds low = 60 degC ≥ high = 60 degC; allowed low < high within [-100, 400] degC",
        ),
        campaign(
            "campaign: unknown scene",
            "scene = \"lce_strip\"",
            "scene = \"lce_blob\"",
            "error: {D}/c.toml: key `campaign.scene`: unknown scene \"lce_blob\"; scenes: lce_strip, lce_strip_crosslink, lce_hinge, lce_beam, lce_crosslink_beam, lce_voxel_beam, photo_point, photo_cure, photo_cantilever, photo_tension, photo_optimize",
        ),
        campaign(
            "campaign: scene not a string",
            "scene = \"lce_strip\"",
            "scene = 3",
            "error: {D}/c.toml: key `campaign.scene`: expected a scene name string, found integer `3`; scenes: lce_strip, lce_strip_crosslink, lce_hinge, lce_beam, lce_crosslink_beam, lce_voxel_beam, photo_point, photo_cure, photo_cantilever, photo_tension, photo_optimize",
        ),
        campaign(
            "campaign: unknown design",
            "design = \"lhs\"",
            "design = \"halton\"",
            "error: {D}/c.toml: key `campaign.design`: value \"halton\" is not allowed; allowed one of iid, lhs, sobol, table",
        ),
        campaign(
            "campaign: unknown key",
            "seed = 1",
            "seed = 1\nthreads = 4",
            "error: {D}/c.toml: unknown key `campaign.threads`; keys of [campaign]: name, scene, samples, seed, design, shard_rows, row_group_rows, fidelity, table, table_keys, max_steps, max_sample_seconds",
        ),
        campaign(
            "campaign: samples wrong type",
            "samples = 4",
            "samples = \"4\"",
            "error: {D}/c.toml: key `campaign.samples`: expected an integer, found `\"4\"`; allowed [1, 100000000]",
        ),
        campaign("campaign: samples missing", "samples = 4\n", "", "error: {D}/c.toml: missing key `campaign.samples`"),
        campaign(
            "campaign: seed negative",
            "seed = 1",
            "seed = -1",
            "error: {D}/c.toml: key `campaign.seed`: value `-1` must be a non-negative integer",
        ),
        campaign(
            "campaign: inverted bounds of a temperature difference",
            "[outputs]",
            "[sample.\"output.step\"]\ndist = \"uniform\"\nlow = \"2 K\"\nhigh = \"1 K\"\n\n[outputs]",
            "error: {D}/c.toml: key `sample.\"output.step\"`: inverted bounds low = 2 K ≥ high = 1 K; allowed low < high within (0, 100) K",
        ),
        campaign(
            "campaign: unknown sampled parameter",
            "[sample.\"material.t_ni\"]",
            "[sample.\"material.tni\"]",
            "error: {D}/c.toml: [sample]: unknown parameter `material.tni` of scene lce_strip; see `morphgen scenes lce_strip`",
        ),
        campaign(
            "campaign: unknown distribution",
            "dist = \"uniform\"",
            "dist = \"gaussian\"",
            "error: {D}/c.toml: key `sample.\"material.t_ni\".dist`: value \"gaussian\" is not allowed; allowed one of uniform, log_uniform, truncated_normal, choice, integer, grid",
        ),
        campaign(
            "campaign: bound missing unit",
            "low = \"60 degC\"",
            "low = 60",
            "error: {D}/c.toml: key `sample.\"material.t_ni\".low`: value 60 has no unit; write it as a string with a unit, e.g. \"60 degC\" (accepted: degC, °C, C, K); allowed [-100, 400] degC",
        ),
        campaign(
            "campaign: bound out of range",
            "high = \"100 degC\"",
            "high = \"500 degC\"",
            "error: {D}/c.toml: key `sample.\"material.t_ni\".high`: value \"500 degC\" is out of range; allowed [-100, 400] degC",
        ),
        campaign(
            "campaign: grid without n",
            "dist = \"uniform\"",
            "dist = \"grid\"",
            "error: {D}/c.toml: missing key `sample.\"material.t_ni\".n` (grid points, integer in [1, 1000000])",
        ),
        campaign(
            "campaign: grid n = 0",
            "dist = \"uniform\"",
            "dist = \"grid\"\nn = 0",
            "error: {D}/c.toml: key `sample.\"material.t_ni\".n`: value `0` is out of range; allowed integer in [1, 1000000]",
        ),
        campaign(
            "campaign: fixed unknown key",
            "[outputs]",
            "[fixed.material]\nq0 = 0.3\nqq = 1\n\n[outputs]",
            "error: {D}/c.toml: [fixed]: unknown key `material.qq`; keys of [material]: q0, t_ni, c, director",
        ),
        campaign(
            "campaign: unknown curve",
            "scalars = [\"lambda_par_end\"]",
            "curves = [{ name = \"nope\" }]",
            "error: {D}/c.toml: key `outputs.curves.name`: scene lce_strip has no curve \"nope\"; available: strip",
        ),
        campaign(
            "campaign: curve points 1",
            "scalars = [\"lambda_par_end\"]",
            "curves = [{ name = \"strip\", points = 1 }]",
            "error: {D}/c.toml: key `outputs.curves.points`: value 1 is out of range; allowed [2, 100000]",
        ),
        campaign(
            "campaign: split out of range",
            "[outputs]",
            "[split]\ntrain = 1.5\n\n[outputs]",
            "error: {D}/c.toml: key `split.train`: value `1.5` is out of range; allowed [0, 1]",
        ),
        // Command-line flags.
        cli(
            "generate --resume with --force",
            CAMPAIGN,
            &["generate", "{D}/c.toml", "--out", "{D}/out", "--resume", "--force"],
            "error: the argument '--resume' cannot be used with '--force'",
        ),
        cli(
            "generate --shard I = N",
            CAMPAIGN,
            &["generate", "{D}/c.toml", "--out", "{D}/out", "--shard", "3/3"],
            "error: --shard 3/3: expected I/N with 0 ≤ I < N, e.g. 0/4",
        ),
        cli(
            "generate --shard N = 0",
            CAMPAIGN,
            &["generate", "{D}/c.toml", "--out", "{D}/out", "--shard", "0/0"],
            "error: --shard 0/0: expected I/N with 0 ≤ I < N, e.g. 0/4",
        ),
        cli(
            "generate --shard not I/N",
            CAMPAIGN,
            &["generate", "{D}/c.toml", "--out", "{D}/out", "--shard", "two"],
            "error: --shard two: expected I/N with 0 ≤ I < N, e.g. 0/4",
        ),
        cli(
            "generate --threads 0",
            CAMPAIGN,
            &["generate", "{D}/c.toml", "--out", "{D}/out", "--threads", "0"],
            threads_error("0"),
        ),
        cli(
            "generate --threads far above the cores",
            CAMPAIGN,
            &["generate", "{D}/c.toml", "--out", "{D}/out", "--threads", "100000"],
            threads_error("100000"),
        ),
        cli(
            "generate --threads not a number",
            CAMPAIGN,
            &["generate", "{D}/c.toml", "--out", "{D}/out", "--threads", "many"],
            "error: invalid value 'many' for '--threads <THREADS>': invalid digit found in string",
        ),
        cli(
            "generate --out is a file",
            CAMPAIGN,
            &["generate", "{D}/c.toml", "--out", "{D}/c.toml", "--quiet"],
            "error: --out {D}/c.toml: exists and is not a folder",
        ),
        cli(
            "generate --out below a file",
            CAMPAIGN,
            &["generate", "{D}/c.toml", "--out", "{D}/c.toml/sub", "--quiet"],
            "error: --out {D}/c.toml/sub: the folder is not writable: Not a directory (os error 20)",
        ),
        cli(
            "generate unreadable campaign",
            "",
            &["generate", "{D}/none.toml", "--out", "{D}/out"],
            "error: cannot read config {D}/none.toml: No such file or directory (os error 2)",
        ),
        cli(
            "spot-check --index with --seed",
            "",
            &["spot-check", "{D}", "--index", "1", "--seed", "2"],
            "error: the argument '--index <INDEX>' cannot be used with '--seed <SEED>'",
        ),
        cli(
            "spot-check without --index or --seed",
            "",
            &["spot-check", "{D}"],
            "error: the following required arguments were not provided:\n  --index <INDEX>",
        ),
        cli(
            "spot-check --index not a number",
            "",
            &["spot-check", "{D}", "--index", "x"],
            "error: invalid value 'x' for '--index <INDEX>': invalid digit found in string",
        ),
        cli(
            "spot-check not a dataset",
            "",
            &["spot-check", "{D}", "--index", "0"],
            "error: {D}: no manifest.json (not a morphgen dataset)",
        ),
        cli("inspect not a dataset", "", &["inspect", "{D}"], "error: {D}: no manifest.json (not a morphgen dataset)"),
        cli(
            "validate not a dataset",
            "",
            &["validate", "{D}"],
            "error: {D}: no manifest.json (not a morphgen dataset)",
        ),
        cli(
            "merge: missing shard folder",
            "",
            &["merge", "{D}/a", "--out", "{D}/merged"],
            "error: merge refused (1 problem(s)); nothing was written:\n  {D}/a: does not exist",
        ),
        cli(
            "merge: shard folder without a dataset",
            "x",
            &["merge", "{D}", "--out", "{D}-merged"],
            "error: merge refused (1 problem(s)); nothing was written:\n  {D}: no manifest.json (not a folder written by morphgen generate)",
        ),
        cli("unknown subcommand", "", &["simulate"], "error: unrecognized subcommand 'simulate'"),
        // Fidelity presets and studies.
        scene_cfg(
            "unknown preset",
            &format!("{HINGE}fidelity = \"fast\"\n"),
            "error: {D}/c.toml: key `fidelity`: value \"fast\" is not allowed; allowed one of draft, standard, reference",
        ),
        scene_cfg(
            "preset not a string",
            &format!("{HINGE}fidelity = 2\n"),
            "error: {D}/c.toml: key `fidelity`: expected a string, found integer `2`; allowed one of draft, standard, reference",
        ),
        cli(
            "--fidelity unknown",
            HINGE,
            &["run", "{D}/c.toml", "--out", "{D}/out", "--fidelity", "best"],
            "error: key `--fidelity`: value \"best\" is not allowed; allowed one of draft, standard, reference",
        ),
        campaign(
            "campaign: unknown preset",
            "design = \"lhs\"",
            "design = \"lhs\"\nfidelity = \"ultra\"",
            "error: {D}/c.toml: key `campaign.fidelity`: value \"ultra\" is not allowed; allowed one of draft, standard, reference, or a tolerance: { tolerance = 1e-3, output = \"headline\" }",
        ),
        cli(
            "fidelity: sweep of an unknown key",
            STRIP,
            &["fidelity", "{D}/c.toml", "--out", "{D}/out", "--sweep", "mesh.cells=4,8"],
            "error: --sweep: unknown key `mesh.cells`; sections: material, heating, output",
        ),
        cli(
            "fidelity: sweep without values",
            STRIP,
            &["fidelity", "{D}/c.toml", "--out", "{D}/out", "--sweep", "material.c"],
            "error: --sweep material.c: expected section.key=v1,v2,…",
        ),
        cli(
            "fidelity: sweep value out of range",
            STRIP,
            &["fidelity", "{D}/c.toml", "--out", "{D}/out", "--sweep", "material.q0=0.5,1.5"],
            "error: --sweep: key `material.q0`: value 1.5 is out of range; allowed [0, 0.999]",
        ),
        cli(
            "fidelity: zero samples",
            STRIP,
            &["fidelity", "{D}/c.toml", "--out", "{D}/out", "--samples", "0"],
            "error: --samples: value 0 is out of range; allowed at least 1",
        ),
        cli(
            "fidelity: out is a foreign folder",
            STRIP,
            &["fidelity", "{D}/c.toml", "--out", "{D}"],
            "error: --out {D}: the folder exists and is not a morphgen result (no fidelity.md); choose another folder",
        ),
    ]
}

/// The first `n` lines of stderr.
fn head(stderr: &[u8], n: usize) -> String {
    String::from_utf8_lossy(stderr).lines().take(n).collect::<Vec<_>>().join("\n")
}

#[test]
fn bad_input_exits_2_with_the_exact_message() {
    let cases = cases();
    assert!(cases.len() >= 25);
    let mut wrong = Vec::new();
    for (i, c) in cases.iter().enumerate() {
        let d = scratch(&format!("{i}"));
        let ds = d.display().to_string();
        if !c.config.is_empty() {
            std::fs::write(d.join("c.toml"), &c.config).unwrap();
        }
        let args: Vec<String> = c.args.iter().map(|a| a.replace("{D}", &ds)).collect();
        let o = Command::new(env!("CARGO_BIN_EXE_morphgen")).args(&args).output().unwrap();
        let want = c.expected.replace("{D}", &ds);
        let got = head(&o.stderr, want.lines().count().max(1));
        let code = o.status.code();
        if code != Some(2) || got != want {
            wrong.push(format!(
                "case {i} ({}): exit {code:?}\n    got:  {:?}\n    want: {:?}",
                c.name,
                got.replace(&ds, "{D}"),
                c.expected
            ));
        }
        // Nothing was written for a rejected input.
        for o in [d.join("out"), d.join("merged"), PathBuf::from(format!("{ds}-merged"))] {
            assert!(!o.exists(), "case {i} ({}) left {} behind", c.name, o.display());
        }
        let _ = std::fs::remove_dir_all(&d);
    }
    assert!(wrong.is_empty(), "{} of {} cases differ:\n{}", wrong.len(), cases.len(), wrong.join("\n"));
}
