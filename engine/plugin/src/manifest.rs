//! The manifest next to every plugin (`name.toml` beside `name.wasm`, or `plugin.toml` in the
//! plugin's folder): who it is, what kind, which interface version it was built for and which
//! capabilities beyond the sandbox's defaults it asks for.

use serde::{Deserialize, Serialize};

use super::error::PluginError;

/// The newest interface version this engine implements (`l2d2:plugin@...`): what
/// `l2d2-sdk` builds against and `plugins new` writes into manifests.
pub const INTERFACE_VERSION: &str = "0.3.0";

/// The interface versions the engine loads. For 0.x the minor number is the major one: a
/// component built against any `0.MINOR.PATCH` of a supported minor loads, whatever the patch
/// (patch releases only fix documentation; they never change a record or a function).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub enum InterfaceVersion {
    /// `l2d2:plugin@0.1.*`: the first SDK (task calls cannot fail, no claims).
    V0_1,
    /// `l2d2:plugin@0.2.*`: fallible task calls, rule claims, no task budget.
    V0_2,
    /// `l2d2:plugin@0.3.*`: convolutional learned models.
    V0_3,
}

impl InterfaceVersion {
    /// Every supported version, oldest first.
    pub const SUPPORTED: [InterfaceVersion; 3] = [Self::V0_1, Self::V0_2, Self::V0_3];

    /// The supported version a dotted version string belongs to, if any.
    pub fn of(version: &str) -> Option<Self> {
        match parse_version(version)? {
            (0, 1, _) => Some(Self::V0_1),
            (0, 2, _) => Some(Self::V0_2),
            (0, 3, _) => Some(Self::V0_3),
            _ => None,
        }
    }

    /// `0.1.*`, `0.2.*` or `0.3.*`, for messages.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::V0_1 => "0.1.*",
            Self::V0_2 => "0.2.*",
            Self::V0_3 => "0.3.*",
        }
    }

    /// The supported versions, for messages: "0.1.*, 0.2.*, 0.3.*".
    pub fn supported_list() -> String {
        Self::SUPPORTED.iter().map(|v| v.as_str()).collect::<Vec<_>>().join(", ")
    }
}

/// The four plugin kinds, one WIT world each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "lowercase")]
pub enum PluginKind {
    /// A task (world `task`).
    Task,
    /// An object-dynamics rule (world `dynamics`).
    Dynamics,
    /// A segmentation backend (world `segmenter`).
    Segmenter,
    /// A baseline sketch method (world `baseline`).
    Baseline,
}

impl PluginKind {
    /// The kind's name as manifests write it.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Task => "task",
            Self::Dynamics => "dynamics",
            Self::Segmenter => "segmenter",
            Self::Baseline => "baseline",
        }
    }

    /// The interface the kind's world exports.
    pub fn export_interface(&self) -> &'static str {
        match self {
            Self::Task => "task-api",
            Self::Dynamics => "dynamics-api",
            Self::Segmenter => "segmenter-api",
            Self::Baseline => "baseline-api",
        }
    }

    /// All kinds.
    pub const ALL: [PluginKind; 4] = [Self::Task, Self::Dynamics, Self::Segmenter, Self::Baseline];
}

/// Capabilities a plugin can ask for beyond the sandbox defaults (no filesystem, network,
/// environment, real clock or entropy).
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, PartialOrd, Ord)]
pub enum Capability {
    /// Real wall and monotonic clocks (default: a frozen clock).
    Clock,
    /// Real entropy (default: a fixed seed, so runs repeat).
    Random,
    /// The engine's environment variables (default: none).
    Env,
    /// Read-only access to a folder beside the plugin, given relative to it.
    Read(String),
}

impl Capability {
    /// Parses `clock`, `random`, `env` or `read:DIR`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "clock" => Some(Self::Clock),
            "random" => Some(Self::Random),
            "env" => Some(Self::Env),
            _ => s
                .strip_prefix("read:")
                .filter(|d| !d.is_empty() && !d.contains("..") && !d.starts_with('/'))
                .map(|d| Self::Read(d.to_string())),
        }
    }

    /// The capability as manifests write it.
    pub fn as_string(&self) -> String {
        match self {
            Self::Clock => "clock".into(),
            Self::Random => "random".into(),
            Self::Env => "env".into(),
            Self::Read(d) => format!("read:{d}"),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ManifestFile {
    name: String,
    kind: String,
    version: String,
    interface: String,
    description: String,
    #[serde(default)]
    capabilities: Vec<String>,
}

/// Whether `name` is a plugin name: lowercase letters, digits and dashes, not starting with a
/// dash.
pub fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && name.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-')
        && !name.starts_with('-')
}

/// A validated manifest.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Manifest {
    /// Lowercase letters, digits and dashes.
    pub name: String,
    /// Plugin kind.
    pub kind: PluginKind,
    /// The plugin's own version.
    pub version: String,
    /// The interface version it was built against.
    pub interface: String,
    /// One line.
    pub description: String,
    /// Capabilities it asks for.
    pub capabilities: Vec<Capability>,
}

/// (major, minor, patch) of a dotted version.
pub fn parse_version(v: &str) -> Option<(u64, u64, u64)> {
    let mut it = v.trim().split('.');
    let a = it.next()?.parse().ok()?;
    let b = it.next().unwrap_or("0").parse().ok()?;
    let c = it.next().unwrap_or("0").split(['-', '+']).next()?.parse().ok()?;
    if it.next().is_some() {
        return None;
    }
    Some((a, b, c))
}

impl Manifest {
    /// Parses and validates manifest text; `origin` names the file in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, PluginError> {
        let bad = |msg: String| PluginError::invalid(origin, "manifest", msg);
        let f: ManifestFile =
            toml::from_str(text).map_err(|e| bad(format!("{origin}: {}", l2d2_core::files::toml_error(text, &e))))?;
        if !valid_name(&f.name) {
            return Err(bad(format!(
                "{origin}: field `name`: expected lowercase letters, digits and dashes, found \"{}\"",
                f.name
            )));
        }
        let kind = match f.kind.as_str() {
            "task" => PluginKind::Task,
            "dynamics" => PluginKind::Dynamics,
            "segmenter" => PluginKind::Segmenter,
            "baseline" => PluginKind::Baseline,
            other => {
                return Err(bad(format!(
                    "{origin}: field `kind`: expected one of task, dynamics, segmenter, baseline, found \"{other}\""
                )));
            }
        };
        if parse_version(&f.version).is_none() {
            return Err(bad(format!(
                "{origin}: field `version`: expected a version like 1.2.3, found \"{}\"",
                f.version
            )));
        }
        if parse_version(&f.interface).is_none() {
            return Err(bad(format!(
                "{origin}: field `interface`: expected the l2d2:plugin version it was built for (e.g. {INTERFACE_VERSION}), found \"{}\"",
                f.interface
            )));
        }
        if InterfaceVersion::of(&f.interface).is_none() {
            return Err(PluginError::new(
                super::PluginErrorKind::Incompatible,
                &f.name,
                "load",
                format!(
                    "{origin}: field `interface`: the plugin was built for l2d2:plugin@{}, but this engine loads {}; rebuild it against l2d2-sdk {INTERFACE_VERSION}",
                    f.interface,
                    InterfaceVersion::supported_list()
                ),
            ));
        }
        if f.description.trim().is_empty() {
            return Err(bad(format!("{origin}: field `description`: expected one line saying what the plugin does")));
        }
        let mut capabilities = Vec::new();
        for c in &f.capabilities {
            let cap = Capability::parse(c).ok_or_else(|| {
                bad(format!(
                    "{origin}: field `capabilities`: unknown capability \"{c}\" (known: clock, random, env, read:DIR)"
                ))
            })?;
            capabilities.push(cap);
        }
        Ok(Self {
            name: f.name,
            kind,
            version: f.version,
            interface: f.interface,
            description: f.description,
            capabilities,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "name = \"lift\"\nkind = \"task\"\nversion = \"0.1.0\"\ninterface = \"0.1.0\"\ndescription = \"Lift a cube.\"\n";

    #[test]
    fn manifests_are_validated() {
        let m = Manifest::parse(GOOD, "lift.toml").unwrap();
        assert_eq!(m.kind, PluginKind::Task);
        let e = Manifest::parse(&GOOD.replace("task", "tusk"), "lift.toml").unwrap_err();
        assert!(e.message.contains("field `kind`") && e.message.contains("lift.toml"), "{e}");
        let e = Manifest::parse(&GOOD.replace("\"lift\"", "\"Lift!\""), "x.toml").unwrap_err();
        assert!(e.message.contains("field `name`"), "{e}");
        let e = Manifest::parse(&GOOD.replace("interface = \"0.1.0\"", "interface = \"1.0.0\""), "x.toml").unwrap_err();
        assert_eq!(e.kind, super::super::PluginErrorKind::Incompatible);
        assert!(e.message.contains("1.0.0") && e.message.contains(INTERFACE_VERSION), "{e}");
        let e = Manifest::parse(&format!("{GOOD}capabilities = [\"network\"]\n"), "x.toml").unwrap_err();
        assert!(e.message.contains("unknown capability \"network\""), "{e}");
        let m = Manifest::parse(&format!("{GOOD}capabilities = [\"clock\", \"read:weights\"]\n"), "x.toml").unwrap();
        assert_eq!(m.capabilities, vec![Capability::Clock, Capability::Read("weights".into())]);
        assert!(Capability::parse("read:../etc").is_none());
    }

    #[test]
    fn the_version_rule_is_applied_as_stated() {
        // 0.x: the minor is the major; any patch of a supported minor loads.
        assert_eq!(InterfaceVersion::of("0.1.0"), Some(InterfaceVersion::V0_1));
        assert_eq!(InterfaceVersion::of("0.1.7"), Some(InterfaceVersion::V0_1));
        assert_eq!(InterfaceVersion::of("0.2.0"), Some(InterfaceVersion::V0_2));
        assert_eq!(InterfaceVersion::of("0.2.13"), Some(InterfaceVersion::V0_2));
        assert_eq!(InterfaceVersion::of("0.3.1"), Some(InterfaceVersion::V0_3));
        for v in ["0.4.0", "1.0.0", "0.0.9", "abc"] {
            assert_eq!(InterfaceVersion::of(v), None, "{v}");
        }
        assert_eq!(InterfaceVersion::of(INTERFACE_VERSION), Some(InterfaceVersion::V0_3));
        let m = Manifest::parse(&GOOD.replace("interface = \"0.1.0\"", "interface = \"0.1.7\""), "x.toml").unwrap();
        assert_eq!(m.interface, "0.1.7");
    }
}
