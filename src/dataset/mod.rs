//! The dataset engine: campaigns, samplers, parallel fan-out, Parquet shards, resume,
//! manifests, statistics, the dataset card and its pictures.
//!
//! Modules, lowest first; each imports only from those listed before it (`LAYERS`, held
//! to by a test):
//! - `design`: seeds, splits and design coordinates (iid, LHS, Sobol, grid) of a sample;
//! - `levels`: the fidelity presets of a scene and their knobs;
//! - `manifest`: what a folder says about itself (manifest, shard entries, layout checks)
//!   and the SHA-256 every checksum goes through;
//! - `table`: design tables (rows given in the campaign or a Parquet/CSV file);
//! - `campaign`: the campaign file, and `Campaign::sample`: seed, split and parameters of
//!   sample i;
//! - `row`: one sample run under the campaign's budget, as a row and the scene's output;
//! - `writer`: the Arrow schema and the Parquet shards;
//! - `stats`: streaming statistics over the shards;
//! - `pictures`: the dataset's pictures, drawn from the shards;
//! - `history`: the run log of a folder and its picture;
//! - `links`: refusing symbolic links in a dataset folder;
//! - `publish`: the dataset card, its front matter and `croissant.json`;
//! - `generate`: `morphgen generate` (fan-out, resume, extension, cluster shards);
//! - `query`: reading a folder back (`inspect`, `spot-check`, `validate`, queries);
//! - `merge`: merging the folders of a cluster run.

pub mod campaign;
pub mod design;
pub mod generate;
pub mod history;
pub mod levels;
pub mod links;
pub mod manifest;
pub mod merge;
pub mod pictures;
pub mod publish;
pub mod query;
pub mod row;
pub mod stats;
pub mod table;
pub mod writer;

/// The modules of this folder, lowest first: each imports only from those before it.
pub const LAYERS: [&str; 15] = [
    "design", "levels", "manifest", "table", "campaign", "row", "writer", "stats", "pictures", "history", "links",
    "publish", "generate", "query", "merge",
];

#[cfg(test)]
mod tests {
    use super::LAYERS;

    /// The modules of this folder that `module`'s source (`text`, its code before its test
    /// module) names through `super::…` or `crate::dataset::…`, in order of appearance.
    fn imports(text: &str) -> Vec<&'static str> {
        let code: String = text
            .split("#[cfg(test)]\nmod tests")
            .next()
            .unwrap_or(text)
            .lines()
            .filter(|l| !l.trim_start().starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n");
        let module = |name: &str| {
            let name = name.trim_start();
            let end = name.find(|ch: char| !(ch.is_alphanumeric() || ch == '_')).unwrap_or(name.len());
            LAYERS.iter().copied().find(|m| *m == &name[..end])
        };
        let mut found = Vec::new();
        for prefix in ["super::", "crate::dataset::"] {
            for (at, _) in code.match_indices(prefix) {
                let rest = &code[at + prefix.len()..];
                let Some(group) = rest.strip_prefix('{') else {
                    found.extend(module(rest));
                    continue;
                };
                // `super::{a, b::{C, D}}` (over several lines, as rustfmt wraps it) names
                // the first segment of each item at the outer level.
                let (mut depth, mut start) = (0usize, Some(0usize));
                for (k, ch) in group.char_indices() {
                    if let Some(s) = start.take() {
                        found.extend(module(&group[s..]));
                    }
                    match ch {
                        '{' => depth += 1,
                        '}' if depth == 0 => break,
                        '}' => depth -= 1,
                        ',' if depth == 0 => start = Some(k + 1),
                        _ => {}
                    }
                }
            }
        }
        found
    }

    /// The imports of `module` (source `text`) that are not strictly below it in [`LAYERS`].
    fn upward(module: &str, text: &str) -> Vec<&'static str> {
        let rank = |m: &str| LAYERS.iter().position(|l| *l == m);
        let own = rank(module);
        imports(text).into_iter().filter(|m| own.is_none() || rank(m) >= own).collect()
    }

    /// Every module of dataset/ with its source, as compiled.
    const SOURCES: [(&str, &str); 15] = [
        ("design", include_str!("design.rs")),
        ("levels", include_str!("levels.rs")),
        ("manifest", include_str!("manifest.rs")),
        ("table", include_str!("table.rs")),
        ("campaign", include_str!("campaign.rs")),
        ("row", include_str!("row.rs")),
        ("writer", include_str!("writer.rs")),
        ("stats", include_str!("stats.rs")),
        ("pictures", include_str!("pictures.rs")),
        ("history", include_str!("history.rs")),
        ("links", include_str!("links.rs")),
        ("publish", include_str!("publish.rs")),
        ("generate", include_str!("generate.rs")),
        ("query", include_str!("query.rs")),
        ("merge", include_str!("merge.rs")),
    ];

    /// Guards the layering of dataset/: a module that imports one at or above it in
    /// `LAYERS` (an import loop in the making) fails here, naming both.
    #[test]
    fn no_module_imports_one_above_it() {
        let declared: Vec<&str> =
            include_str!("mod.rs").lines().filter_map(|l| l.strip_prefix("pub mod ")?.strip_suffix(';')).collect();
        let mut listed: Vec<&str> = LAYERS.to_vec();
        listed.sort_unstable();
        assert_eq!(declared, listed, "every module of dataset/ has its place in LAYERS");
        assert_eq!(SOURCES.map(|(m, _)| m), LAYERS, "every module's source is read");
        let bad: Vec<String> = SOURCES
            .iter()
            .flat_map(|(m, text)| upward(m, text).into_iter().map(move |u| format!("{m} imports {u}")))
            .collect();
        assert!(bad.is_empty(), "imports against the order of LAYERS: {bad:?}");
    }

    /// The check itself finds an upward import in each form a module is named by.
    #[test]
    fn an_upward_import_is_found() {
        assert_eq!(upward("manifest", "use super::generate::write_atomic;\n"), ["generate"]);
        assert_eq!(upward("stats", "use super::{design, pictures::Picture};\n"), ["pictures"]);
        assert_eq!(upward("row", "use super::{\n    design::{Design, Draw},\n    writer,\n};\n"), ["writer"]);
        assert_eq!(upward("row", "    let c = crate::dataset::campaign::Campaign::parse(t);\n"), Vec::<&str>::new());
        assert_eq!(upward("campaign", "    x(crate::dataset::row::compute(c, 0));\n"), ["row"]);
        assert_eq!(upward("table", "// super::generate is named in a comment only\n"), Vec::<&str>::new());
        assert_eq!(upward("links", "#[cfg(test)]\nmod tests {\n    use super::merge;\n}\n"), Vec::<&str>::new());
    }
}
