//! What a study is (SPEC §7): a base configuration, blocks of varied
//! parameters, and how the tests are grouped for overlays, Mohr circles and
//! regressions. Read from a study file (TOML) or built by a preset, expanded
//! into the ordered list of tests, and written back into the study folder as
//! `study.toml` (so that `triax report DIR` and a rerun see the same study).
//!
//! ```toml
//! [study]
//! name = "friction"
//! description = "q_peak against the friction coefficient"
//! sets = ["test.final_axial_strain=0.02"]   # applied to the base (like --set)
//! mohr_cohesion = false                      # Mohr-Coulomb fit with cohesion
//! replicates = 1                             # specimens per configuration (seeds vary)
//! repeat = 1                                 # each test run this many times, identically
//! measured_curve = "lab.csv"                 # (ε1, q kPa) overlaid on q–ε1
//!
//! [base]                  # a run configuration (same keys as `triax config`)
//! contact.kn_n_per_m = 1.0e6
//!
//! [[vary]]                # one block; several [[vary]] blocks are run in turn
//! group = "mu"            # name of the block (overlay plots, regressions)
//! mode = "product"        # "product" (every combination) | "zip" (row by row)
//! labels = ["a", "b"]     # optional test labels, one per test of the block
//! split_by = ["test.confining_pressure_kpa"]   # one overlay per value of these
//! size_parameter = "contact.friction"          # x of the regressions
//! size_label = "friction μ"
//! replicates = 3          # optional: this block's replicates (default: [study]'s)
//! contact.friction = [0.3, 0.6]                # any config key: a list of values
//! ```
//!
//! `[vary]` (a single table) is one block. Varied keys are read in
//! alphabetical order (TOML tables are unordered); in product mode the first
//! key varies slowest. A `kind` key is applied before its siblings, so that a
//! gradation kind can vary along with its keys.
//!
//! **Replicates and repeats.** `replicates = N` makes N specimens of each
//! configuration that differ only by the seed of their generation:
//! replicate k gets `specimen.seed` = the configuration's seed + k − 1, so
//! replicate 1 is the configuration itself, under its own name, and
//! replicate k ≥ 2 is named `<name>-s<k>`. Their results are pooled into
//! means and Student-t intervals per configuration. `repeat = N` runs each
//! test (each replicate) N times with the same seed, `<name>-r<n>`, and the
//! runs are compared for determinism; only the first run of each enters the
//! tables, fits and intervals.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};

use crate::config::{self, Config};

/// How the values of several varied keys combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Every combination (the first key varies slowest).
    Product,
    /// The i-th values of every key form the i-th test.
    Zip,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::Product => "product",
            Mode::Zip => "zip",
        }
    }
}

/// One block of varied parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct VaryBlock {
    /// Name of the block (test names, overlay plots).
    pub group: String,
    /// How the keys combine.
    pub mode: Mode,
    /// Varied config keys and their values.
    pub params: Vec<(String, Vec<toml::Value>)>,
    /// Test labels, one per test of the block (empty: from the values).
    pub labels: Vec<String>,
    /// Keys whose values split the block into overlay groups.
    pub split_by: Vec<String>,
    /// The x of the regressions: a config key (with `[i]` for an array
    /// element), or a summary field (`d50_mm`, `derived.grading.d_max_mm`).
    pub size_parameter: Option<String>,
    /// Axis label of the size parameter.
    pub size_label: Option<String>,
    /// Specimens per configuration, seeds varied (`None`: the study's
    /// [`StudyDef::replicates`]).
    pub replicates: Option<u32>,
}

/// A whole study.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyDef {
    /// Name (letters, digits, `. _ -`).
    pub name: String,
    /// What the study is for (shown in the report).
    pub description: String,
    /// The base configuration table.
    pub base: toml::Table,
    /// `--set` overrides applied to the base before the varied parameters.
    pub sets: Vec<String>,
    /// Fit the Mohr–Coulomb envelope with cohesion (default: through the origin).
    pub mohr_cohesion: bool,
    /// Each test run this many times (the repeats must be identical).
    pub repeat: u32,
    /// Specimens per configuration, each with its own seed, for the blocks
    /// that do not say ([`VaryBlock::replicates`]).
    pub replicates: u32,
    /// A measured (ε1, q) curve to overlay, CSV.
    pub measured_curve: Option<String>,
    /// The blocks of varied parameters, run in turn.
    pub blocks: Vec<VaryBlock>,
}

/// One test of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct TestDef {
    /// Folder and `run.name` of the test.
    pub name: String,
    /// Short label (legends).
    pub label: String,
    /// Index of its block.
    pub block: usize,
    /// Overlay group: the block's name plus the values of its `split_by` keys.
    pub group: String,
    /// The varied keys and their values, in the order they are applied.
    pub params: Vec<(String, toml::Value)>,
    /// Repeat number (1-based).
    pub repeat: u32,
    /// Replicate number (1-based): the specimen seed is the configuration's
    /// plus `replicate − 1`.
    pub replicate: u32,
    /// The configuration's name: the test's without the replicate and
    /// repeat suffixes (`case2-01-4` for `case2-01-4-s2-r1`). Tests with the
    /// same configuration differ only by the seed (and the repeat number).
    pub configuration: String,
}

impl TestDef {
    /// Whether this test is the first run of its replicate: the one that
    /// enters the tables, fits and intervals (the other repeats are checks
    /// of determinism).
    pub fn first_run(&self) -> bool {
        self.repeat == 1
    }
}

const BLOCK_KEYS: [&str; 8] = [
    "group",
    "mode",
    "labels",
    "split_by",
    "size_parameter",
    "size_label",
    "replicates",
    "name",
];

/// Largest `repeat` and `replicates`.
const MAX_COUNT: i64 = 100;

/// The seed key that replicates vary.
pub const SEED_KEY: &str = "specimen.seed";

fn count(v: &toml::Value, what: &str) -> Result<u32> {
    v.as_integer()
        .filter(|n| (1..=MAX_COUNT).contains(n))
        .map(|n| n as u32)
        .ok_or_else(|| anyhow!("{what} must be an integer 1..{MAX_COUNT}"))
}

/// A TOML value as `--set` text (parses back to the same value).
pub fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => config::fmt_float(*f),
        toml::Value::Array(items) => {
            let parts: Vec<String> = items.iter().map(value_text).collect();
            format!("[{}]", parts.join(", "))
        }
        other => other.to_string(),
    }
}

/// A value for test names: `0.3`, `4-6`, `mixture`.
fn value_short(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(f) => format!("{f}"),
        toml::Value::Array(items) => items.iter().map(value_short).collect::<Vec<_>>().join("-"),
        other => other.to_string(),
    }
}

/// Letters, digits, `. _ -` only (folder and run names).
pub fn sanitize(s: &str) -> String {
    let out: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            }
        })
        .collect();
    if out.is_empty() {
        "test".into()
    } else {
        out
    }
}

fn leaf(key: &str) -> &str {
    key.rsplit('.').next().unwrap_or(key)
}

/// Flattens `{contact: {friction: [..]}}` into `("contact.friction", [..])`.
fn flatten(prefix: &str, table: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => flatten(&key, t, out),
            other => out.push((key, other.clone())),
        }
    }
}

fn string_list(v: &toml::Value, what: &str) -> Result<Vec<String>> {
    let items = v
        .as_array()
        .ok_or_else(|| anyhow!("{what}: expected an array of strings"))?;
    items
        .iter()
        .map(|i| {
            i.as_str()
                .map(str::to_string)
                .ok_or_else(|| anyhow!("{what}: expected an array of strings, found {i}"))
        })
        .collect()
}

fn parse_block(index: usize, table: &toml::Table) -> Result<VaryBlock> {
    let what = format!("[[vary]] block {}", index + 1);
    let mut block = VaryBlock {
        group: format!("g{}", index + 1),
        mode: Mode::Product,
        params: Vec::new(),
        labels: Vec::new(),
        split_by: Vec::new(),
        size_parameter: None,
        size_label: None,
        replicates: None,
    };
    let mut rest = toml::Table::new();
    for (k, v) in table {
        let text = |v: &toml::Value| {
            v.as_str()
                .map(str::to_string)
                .ok_or_else(|| anyhow!("{what}: `{k}` must be a string"))
        };
        match k.as_str() {
            "group" | "name" => block.group = text(v)?,
            "mode" => {
                block.mode = match text(v)?.as_str() {
                    "product" => Mode::Product,
                    "zip" => Mode::Zip,
                    other => bail!("{what}: mode = \"{other}\": expected \"product\" | \"zip\""),
                }
            }
            "labels" => block.labels = string_list(v, &format!("{what}: labels"))?,
            "split_by" => block.split_by = string_list(v, &format!("{what}: split_by"))?,
            "size_parameter" => block.size_parameter = Some(text(v)?),
            "size_label" => block.size_label = Some(text(v)?),
            "replicates" => block.replicates = Some(count(v, &format!("{what}: replicates"))?),
            _ => {
                rest.insert(k.clone(), v.clone());
            }
        }
    }
    let mut flat = Vec::new();
    flatten("", &rest, &mut flat);
    for (key, v) in flat {
        let values = v.as_array().cloned().ok_or_else(|| {
            anyhow!(
                "{what}: `{key}` must be a list of values, e.g. {key} = [{}]",
                value_text(&v)
            )
        })?;
        if values.is_empty() {
            bail!("{what}: `{key}` has no values");
        }
        block.params.push((key, values));
    }
    if block.params.is_empty() {
        bail!(
            "{what}: no varied key (a block holds `config.key = [values]` and optionally {})",
            BLOCK_KEYS.join(", ")
        );
    }
    if block.mode == Mode::Zip {
        let n = block.params[0].1.len();
        if let Some((k, v)) = block.params.iter().find(|(_, v)| v.len() != n) {
            bail!(
                "{what}: mode = \"zip\" needs lists of equal length: `{}` has {n} values, `{k}` has {}",
                block.params[0].0,
                v.len()
            );
        }
    }
    for key in &block.split_by {
        if !block.params.iter().any(|(k, _)| k == key) {
            bail!("{what}: split_by names `{key}`, which the block does not vary");
        }
    }
    Ok(block)
}

impl StudyDef {
    /// Parses a study file's text. `base_dir` resolves a relative
    /// `specimen.packing_file` and `measured_curve`.
    pub fn from_toml_str(text: &str, origin: &str, base_dir: Option<&Path>) -> Result<Self> {
        let root: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| anyhow!("{origin}: {}", e.to_string().trim()))?;
        let mut def = StudyDef {
            name: "study".into(),
            description: String::new(),
            base: toml::Table::new(),
            sets: Vec::new(),
            mohr_cohesion: false,
            repeat: 1,
            replicates: 1,
            measured_curve: None,
            blocks: Vec::new(),
        };
        for (k, v) in &root {
            match k.as_str() {
                "study" => {
                    let t = v
                        .as_table()
                        .ok_or_else(|| anyhow!("{origin}: [study] must be a table"))?;
                    for (k, v) in t {
                        let s = || {
                            v.as_str().map(str::to_string).ok_or_else(|| {
                                anyhow!("{origin}: [study] {k} must be a string")
                            })
                        };
                        match k.as_str() {
                            "name" => def.name = s()?,
                            "description" => def.description = s()?,
                            "sets" => def.sets = string_list(v, &format!("{origin}: [study] sets"))?,
                            "mohr_cohesion" => {
                                def.mohr_cohesion = v.as_bool().ok_or_else(|| {
                                    anyhow!("{origin}: [study] mohr_cohesion must be true or false")
                                })?
                            }
                            "repeat" => def.repeat = count(v, &format!("{origin}: [study] repeat"))?,
                            "replicates" => {
                                def.replicates = count(v, &format!("{origin}: [study] replicates"))?
                            }
                            "measured_curve" => {
                                let p = PathBuf::from(s()?);
                                let p = match base_dir {
                                    Some(d) if p.is_relative() => d.join(p),
                                    _ => p,
                                };
                                def.measured_curve = Some(p.display().to_string());
                            }
                            other => bail!(
                                "{origin}: unknown key [study] {other} (allowed: name, description, \
                                 sets, mohr_cohesion, repeat, replicates, measured_curve)"
                            ),
                        }
                    }
                }
                "base" => {
                    let mut t = v
                        .as_table()
                        .cloned()
                        .ok_or_else(|| anyhow!("{origin}: [base] must be a table"))?;
                    if let (Some(dir), Some(toml::Value::Table(s))) = (base_dir, t.get_mut("specimen")) {
                        if let Some(toml::Value::String(f)) = s.get_mut("packing_file") {
                            if !f.is_empty() && Path::new(f.as_str()).is_relative() {
                                *f = dir.join(f.as_str()).display().to_string();
                            }
                        }
                    }
                    def.base = t;
                }
                "vary" => match v {
                    toml::Value::Table(t) => def.blocks.push(parse_block(0, t)?),
                    toml::Value::Array(items) => {
                        for (i, item) in items.iter().enumerate() {
                            let t = item
                                .as_table()
                                .ok_or_else(|| anyhow!("{origin}: [[vary]] entries must be tables"))?;
                            def.blocks.push(parse_block(i, t)?);
                        }
                    }
                    _ => bail!("{origin}: `vary` must be a table [vary] or tables [[vary]]"),
                },
                other => bail!("{origin}: unknown table [{other}] (allowed: [study], [base], [vary] or [[vary]])"),
            }
        }
        if def.blocks.is_empty() {
            bail!("{origin}: no [vary] or [[vary]] block: nothing varies");
        }
        def.name = sanitize(&def.name);
        def.tests()?;
        Ok(def)
    }

    /// Reads a study file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read study file {}", path.display()))?;
        Self::from_toml_str(&text, &path.display().to_string(), path.parent())
    }

    /// The study as a study file (`study.toml` of the study folder).
    pub fn to_toml(&self) -> String {
        let mut root = toml::Table::new();
        let mut study = toml::Table::new();
        study.insert("name".into(), self.name.clone().into());
        study.insert("description".into(), self.description.clone().into());
        study.insert(
            "sets".into(),
            toml::Value::Array(self.sets.iter().map(|s| s.clone().into()).collect()),
        );
        study.insert("mohr_cohesion".into(), self.mohr_cohesion.into());
        study.insert("repeat".into(), i64::from(self.repeat).into());
        study.insert("replicates".into(), i64::from(self.replicates).into());
        if let Some(m) = &self.measured_curve {
            study.insert("measured_curve".into(), m.clone().into());
        }
        root.insert("study".into(), study.into());
        root.insert("base".into(), self.base.clone().into());
        let blocks: Vec<toml::Value> = self
            .blocks
            .iter()
            .map(|b| {
                let mut t = toml::Table::new();
                t.insert("group".into(), b.group.clone().into());
                t.insert("mode".into(), b.mode.name().into());
                let strings =
                    |v: &[String]| toml::Value::Array(v.iter().map(|s| s.clone().into()).collect());
                if !b.labels.is_empty() {
                    t.insert("labels".into(), strings(&b.labels));
                }
                if !b.split_by.is_empty() {
                    t.insert("split_by".into(), strings(&b.split_by));
                }
                if let Some(s) = &b.size_parameter {
                    t.insert("size_parameter".into(), s.clone().into());
                }
                if let Some(s) = &b.size_label {
                    t.insert("size_label".into(), s.clone().into());
                }
                if let Some(n) = b.replicates {
                    t.insert("replicates".into(), i64::from(n).into());
                }
                for (k, values) in &b.params {
                    // Quoted dotted keys keep the block flat and unambiguous.
                    t.insert(k.clone(), toml::Value::Array(values.clone()));
                }
                toml::Value::Table(t)
            })
            .collect();
        root.insert("vary".into(), toml::Value::Array(blocks));
        format!(
            "# Study definition written by triax; `triax study study.toml` reruns it.\n{}",
            toml::to_string(&root).unwrap_or_default()
        )
    }

    /// Specimens per configuration of block `b`: its own `replicates`, or
    /// the study's.
    pub fn block_replicates(&self, b: &VaryBlock) -> u32 {
        b.replicates.unwrap_or(self.replicates)
    }

    /// Whether any block has replicates (seeds varied).
    pub fn has_replicates(&self) -> bool {
        self.blocks.iter().any(|b| self.block_replicates(b) > 1)
    }

    /// The tests, in study order: block by block, configuration by
    /// configuration, then replicates, then repeats.
    pub fn tests(&self) -> Result<Vec<TestDef>> {
        let mut tests = Vec::new();
        let mut names = BTreeSet::new();
        for (bi, b) in self.blocks.iter().enumerate() {
            let replicates = self.block_replicates(b);
            if replicates > 1 && b.params.iter().any(|(k, _)| k == SEED_KEY) {
                bail!(
                    "study block `{}`: varies `{SEED_KEY}` and has replicates = {replicates}; the \
                     replicates set the seed (the configuration's + 0, 1, …): vary one or the other",
                    b.group
                );
            }
            let rows: Vec<Vec<(String, toml::Value)>> = match b.mode {
                Mode::Zip => (0..b.params[0].1.len())
                    .map(|i| {
                        b.params
                            .iter()
                            .map(|(k, v)| (k.clone(), v[i].clone()))
                            .collect()
                    })
                    .collect(),
                Mode::Product => {
                    let mut rows: Vec<Vec<(String, toml::Value)>> = vec![Vec::new()];
                    for (k, values) in &b.params {
                        rows = rows
                            .into_iter()
                            .flat_map(|row| {
                                values.iter().map(move |v| {
                                    let mut r = row.clone();
                                    r.push((k.clone(), v.clone()));
                                    r
                                })
                            })
                            .collect();
                    }
                    rows
                }
            };
            if !b.labels.is_empty() && b.labels.len() != rows.len() {
                bail!(
                    "study block `{}`: {} labels for {} tests",
                    b.group,
                    b.labels.len(),
                    rows.len()
                );
            }
            // Keys with one value in the whole block stay out of names.
            let varying: Vec<&String> = b
                .params
                .iter()
                .filter(|(_, v)| v.iter().any(|x| *x != v[0]))
                .map(|(k, _)| k)
                .collect();
            for (ri, mut row) in rows.into_iter().enumerate() {
                // The keys that vary, as in the names: a key held at one
                // value (the `paper` preset carries each part's base values
                // as such keys) would only lengthen every legend entry. A
                // block where nothing varies is labelled by its group.
                let label = b.labels.get(ri).cloned().unwrap_or_else(|| {
                    let parts: Vec<String> = row
                        .iter()
                        .filter(|(k, _)| varying.contains(&k))
                        .map(|(k, v)| format!("{}={}", leaf(k), value_short(v)))
                        .collect();
                    if parts.is_empty() {
                        b.group.clone()
                    } else {
                        parts.join(" ")
                    }
                });
                let split: Vec<String> = b
                    .split_by
                    .iter()
                    .filter_map(|s| row.iter().find(|(k, _)| k == s))
                    .map(|(k, v)| format!("{}={}", leaf(k), value_short(v)))
                    .collect();
                let group = if split.is_empty() {
                    b.group.clone()
                } else {
                    format!("{} {}", b.group, split.join(" "))
                };
                // A `kind` first: it drops the keys of the other kinds.
                row.sort_by_key(|(k, _)| !k.ends_with(".kind"));
                // Values only (the keys are in results.csv), or the label.
                let tag = b.labels.get(ri).cloned().unwrap_or_else(|| {
                    row.iter()
                        .filter(|(k, _)| varying.contains(&k))
                        .map(|(_, v)| value_short(v))
                        .collect::<Vec<_>>()
                        .join("_")
                });
                // A block whose keys each take one value has no tag: its
                // test is `<group>-01`, not `<group>-01-`.
                let configuration = sanitize(&if tag.is_empty() {
                    format!("{}-{:02}", b.group, ri + 1)
                } else {
                    format!("{}-{:02}-{}", b.group, ri + 1, tag.replace(' ', "_"))
                });
                for replicate in 1..=replicates {
                    for rep in 1..=self.repeat {
                        // Replicate 1 keeps the configuration's name: raising
                        // `replicates` keeps a study's finished tests.
                        let mut name = configuration.clone();
                        let mut label = label.clone();
                        if replicate > 1 {
                            name.push_str(&format!("-s{replicate}"));
                        }
                        if replicates > 1 {
                            label.push_str(&format!(" (replicate {replicate})"));
                        }
                        if self.repeat > 1 {
                            name.push_str(&format!("-r{rep}"));
                            label.push_str(&format!(" (run {rep})"));
                        }
                        if !names.insert(name.clone()) {
                            bail!("study: two tests are named `{name}` (give the blocks different groups)");
                        }
                        tests.push(TestDef {
                            name,
                            label,
                            block: bi,
                            group: group.clone(),
                            params: row.clone(),
                            repeat: rep,
                            replicate,
                            configuration: configuration.clone(),
                        });
                    }
                }
            }
        }
        Ok(tests)
    }

    /// The `--set` list of one test: the study's sets, its varied
    /// parameters, its name.
    pub fn test_sets(&self, t: &TestDef) -> Vec<String> {
        let mut sets = self.sets.clone();
        sets.extend(
            t.params
                .iter()
                .map(|(k, v)| format!("{k}={}", value_text(v))),
        );
        sets.push(format!("run.name={}", t.name));
        sets
    }

    /// The resolved configuration of one test (every error names its key):
    /// the base, the study's sets, the test's varied keys and name, and for
    /// replicate k the configuration's `specimen.seed` + k − 1.
    pub fn test_config(&self, t: &TestDef) -> Result<Config> {
        let text = toml::to_string(&self.base).context("study base table")?;
        let mut c = config::from_toml_str(
            &text,
            &format!("study `{}` [base]", self.name),
            None,
            &self.test_sets(t),
        )
        .map_err(|e| {
            anyhow!(
                "test `{}` of study `{}`: invalid configuration:\n{e}",
                t.name,
                self.name
            )
        })?;
        c.specimen.seed = replicate_seed(c.specimen.seed, t.replicate).ok_or_else(|| {
            anyhow!(
                "test `{}` of study `{}`: {SEED_KEY} = {} + {} (replicate {}) is above the largest \
                 seed, {}",
                t.name,
                self.name,
                c.specimen.seed,
                t.replicate.saturating_sub(1),
                t.replicate,
                i64::MAX
            )
        })?;
        Ok(c)
    }
}

/// The specimen seed of replicate `replicate` (1-based) of a configuration
/// whose seed is `seed`: `seed + replicate − 1`; `None` past the largest
/// seed a TOML integer holds.
pub fn replicate_seed(seed: u64, replicate: u32) -> Option<u64> {
    seed.checked_add(u64::from(replicate.max(1) - 1))
        .filter(|s| *s <= i64::MAX as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = r#"
[study]
name = "demo"
description = "two blocks"
sets = ["test.final_axial_strain=0.01"]

[base]
specimen.diameter_mm = 30.0
[base.test]
confining_pressure_kpa = 50.0

[[vary]]
group = "prod"
split_by = ["test.confining_pressure_kpa"]
contact.friction = [0.3, 0.6]
test.confining_pressure_kpa = [100.0, 200.0, 300.0]

[[vary]]
group = "one"
contact.friction = [0.5]
contact.kn_n_per_m = [2e5]

[[vary]]
group = "zip"
mode = "zip"
labels = ["small", "large"]
size_parameter = "specimen.gradation.diameters_mm[1]"
specimen.gradation.kind = ["mixture", "mixture"]
specimen.gradation.diameters_mm = [[4.0, 6.0], [4.0, 8.0]]
specimen.gradation.volume_fractions = [[0.9, 0.1], [0.9, 0.1]]
"#;

    #[test]
    fn product_and_zip_blocks_expand_in_order() {
        let def = StudyDef::from_toml_str(FILE, "demo.toml", None).unwrap();
        let tests = def.tests().unwrap();
        assert_eq!(tests.len(), 6 + 1 + 2);
        // Labels name the keys that vary in their block, and only those.
        assert_eq!(tests[4].label, "friction=0.6 confining_pressure_kpa=200");
        // A block where nothing varies is labelled and named by its group.
        assert_eq!(tests[6].label, "one");
        assert_eq!(tests[6].name, "one-01");
        let tests: Vec<TestDef> = tests.into_iter().filter(|t| t.group != "one").collect();
        // Product: keys alphabetical, the first (contact.friction) slowest.
        let first: Vec<(f64, f64)> = tests[..6]
            .iter()
            .map(|t| {
                (
                    t.params[0].1.as_float().unwrap(),
                    t.params[1].1.as_float().unwrap(),
                )
            })
            .collect();
        assert_eq!(
            first,
            vec![
                (0.3, 100.0),
                (0.3, 200.0),
                (0.3, 300.0),
                (0.6, 100.0),
                (0.6, 200.0),
                (0.6, 300.0)
            ]
        );
        assert_eq!(tests[0].group, "prod confining_pressure_kpa=100");
        assert_eq!(tests[3].group, tests[0].group);
        // Zip: row by row, labels used, the kind applied first.
        assert_eq!(tests[6].label, "small");
        assert_eq!(tests[7].params[0].0, "specimen.gradation.kind");
        assert_eq!(
            tests[7].params[1].1,
            toml::Value::Array(vec![4.0.into(), 8.0.into()])
        );
        let names: BTreeSet<_> = tests.iter().map(|t| t.name.clone()).collect();
        assert_eq!(names.len(), tests.len());
    }

    #[test]
    fn test_configs_resolve_with_base_sets_and_varied_keys() {
        let def = StudyDef::from_toml_str(FILE, "demo.toml", None).unwrap();
        let tests = def.tests().unwrap();
        let c = def.test_config(&tests[4]).unwrap();
        assert_eq!(c.specimen.diameter_mm, 30.0);
        assert_eq!(c.test.final_axial_strain, 0.01);
        assert_eq!(c.contact.friction, 0.6);
        assert_eq!(c.test.confining_pressure_kpa, 200.0);
        assert_eq!(c.run.name, tests[4].name);
        let z = def.test_config(&tests[8]).unwrap();
        assert_eq!(z.specimen.gradation.d_max_mm(), 8.0);
    }

    #[test]
    fn written_study_file_reads_back_the_same() {
        let def = StudyDef::from_toml_str(FILE, "demo.toml", None).unwrap();
        let again = StudyDef::from_toml_str(&def.to_toml(), "study.toml", None).unwrap();
        assert_eq!(again, def);
    }

    #[test]
    fn a_single_vary_table_is_one_block() {
        let text = "[vary]\nmode = \"zip\"\ncontact.kn_n_per_m = [1e5, 1e6]\ncontact.ks_n_per_m = [1e5, 1e6]\n";
        let def = StudyDef::from_toml_str(text, "s.toml", None).unwrap();
        let tests = def.tests().unwrap();
        assert_eq!(tests.len(), 2);
        assert_eq!(tests[1].params.len(), 2);
    }

    const REPLICATED: &str = r#"
[study]
name = "seeds"
replicates = 3
[base]
specimen.seed = 7
[[vary]]
group = "d"
specimen.gradation.diameter_mm = [4.0, 6.0]
[[vary]]
group = "one"
replicates = 1
contact.friction = [0.5]
"#;

    #[test]
    fn replicates_get_distinct_stable_seeds_and_names() {
        let def = StudyDef::from_toml_str(REPLICATED, "seeds.toml", None).unwrap();
        let tests = def.tests().unwrap();
        let got: Vec<(String, u32, u64)> = tests
            .iter()
            .map(|t| {
                let c = def.test_config(t).unwrap();
                assert_eq!(c.run.name, t.name);
                (t.name.clone(), t.replicate, c.specimen.seed)
            })
            .collect();
        let want = [
            ("d-01-4", 1, 7),
            ("d-01-4-s2", 2, 8),
            ("d-01-4-s3", 3, 9),
            ("d-02-6", 1, 7),
            ("d-02-6-s2", 2, 8),
            ("d-02-6-s3", 3, 9),
            // The block's own `replicates = 1` overrides the study's.
            ("one-01", 1, 7),
        ]
        .map(|(n, r, s)| (n.to_string(), r, s));
        assert_eq!(got, want);
        // Replicates differ only by the seed: one configuration.
        assert!(tests[..3].iter().all(|t| t.configuration == "d-01-4"));
        assert_eq!(tests[1].label, "diameter_mm=4 (replicate 2)");
        let (a, b) = (
            def.test_config(&tests[0]).unwrap(),
            def.test_config(&tests[1]).unwrap(),
        );
        let mut b = b;
        b.specimen.seed = a.specimen.seed;
        b.run.name.clone_from(&a.run.name);
        assert_eq!(a, b);
        // The same definition, read again or written and read back, gives
        // the same tests and seeds.
        let again = StudyDef::from_toml_str(REPLICATED, "seeds.toml", None).unwrap();
        assert_eq!(again.tests().unwrap(), tests);
        let back = StudyDef::from_toml_str(&def.to_toml(), "study.toml", None).unwrap();
        assert_eq!(back, def);
        let seeds: Vec<u64> = back
            .tests()
            .unwrap()
            .iter()
            .map(|t| back.test_config(t).unwrap().specimen.seed)
            .collect();
        assert_eq!(seeds, want.map(|w| w.2));
    }

    #[test]
    fn identical_repeats_of_each_replicate_keep_its_seed() {
        let text = REPLICATED.replace("replicates = 3\n", "replicates = 2\nrepeat = 2\n");
        let def = StudyDef::from_toml_str(&text, "seeds.toml", None).unwrap();
        let tests = def.tests().unwrap();
        let got: Vec<(&str, u64)> = tests[..4]
            .iter()
            .map(|t| (t.name.as_str(), def.test_config(t).unwrap().specimen.seed))
            .collect();
        assert_eq!(
            got,
            [
                ("d-01-4-r1", 7),
                ("d-01-4-r2", 7),
                ("d-01-4-s2-r1", 8),
                ("d-01-4-s2-r2", 8)
            ]
        );
        assert_eq!(tests[3].label, "diameter_mm=4 (replicate 2) (run 2)");
        assert!(tests[..4].iter().all(|t| t.configuration == "d-01-4"));
        // Without replicates the names and seeds are those of before.
        let plain = StudyDef::from_toml_str(FILE, "demo.toml", None).unwrap();
        assert!(plain.tests().unwrap().iter().all(|t| t.replicate == 1
            && t.configuration == t.name
            && plain.test_config(t).unwrap().specimen.seed == 1));
    }

    #[test]
    fn replicates_and_a_varied_seed_or_an_overflowing_seed_are_refused() {
        let text = "[study]\nreplicates = 2\n[vary]\nspecimen.seed = [1, 2]\n";
        let e = StudyDef::from_toml_str(text, "s.toml", None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("specimen.seed") && e.contains("replicates"),
            "{e}"
        );
        for bad in ["replicates = 0", "replicates = 101", "replicates = \"3\""] {
            let text = format!("[study]\n{bad}\n[vary]\ncontact.friction = [0.3]\n");
            let e = StudyDef::from_toml_str(&text, "s.toml", None)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("replicates must be an integer 1..100"),
                "{bad}: {e}"
            );
        }
        let text = format!(
            "[study]\nreplicates = 2\n[base]\nspecimen.seed = {}\n[vary]\ncontact.friction = [0.3]\n",
            i64::MAX
        );
        let def = StudyDef::from_toml_str(&text, "s.toml", None).unwrap();
        let tests = def.tests().unwrap();
        assert_eq!(
            def.test_config(&tests[0]).unwrap().specimen.seed,
            i64::MAX as u64
        );
        let e = format!("{:#}", def.test_config(&tests[1]).unwrap_err());
        assert!(e.contains("specimen.seed"), "{e}");
    }

    #[test]
    fn bad_study_files_are_refused_with_the_reason() {
        let cases = [
            (
                "[vary]\nmode = \"zip\"\na.b = [1, 2]\nc.d = [1]\n",
                "equal length",
            ),
            ("[vary]\nmode = \"cross\"\na.b = [1]\n", "mode"),
            ("[vary]\ncontact.friction = 0.3\n", "list of values"),
            ("[study]\nnam = \"x\"\n[vary]\na.b = [1]\n", "unknown key"),
            ("[study]\nname = \"x\"\n", "nothing varies"),
            ("[vary]\nsplit_by = [\"x.y\"]\na.b = [1]\n", "split_by"),
        ];
        for (text, expect) in cases {
            let e = StudyDef::from_toml_str(text, "s.toml", None)
                .unwrap_err()
                .to_string();
            assert!(e.contains(expect), "{text:?}: {e}");
        }
        // A key the config does not know is caught when the test is resolved.
        let def =
            StudyDef::from_toml_str("[vary]\ncontact.frction = [0.3]\n", "s.toml", None).unwrap();
        let e = def.test_config(&def.tests().unwrap()[0]).unwrap_err();
        assert!(format!("{e:#}").contains("contact.frction"), "{e:#}");
    }
}
