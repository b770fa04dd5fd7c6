//! The ROS 2 command line (`--ros-args ... [--]`) and environment, as every ROS 2 node takes
//! them. ros2-client parses none of this.

use std::path::PathBuf;

use super::names::Remap;
use super::settings::{ParameterValue, yaml_value};

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum LogLevel {
    Debug,
    Info,
    Warn,
    Error,
    Fatal,
}

impl LogLevel {
    pub(crate) fn parse(s: &str) -> Result<LogLevel, String> {
        match s.to_ascii_lowercase().as_str() {
            "debug" => Ok(LogLevel::Debug),
            "info" => Ok(LogLevel::Info),
            "warn" | "warning" => Ok(LogLevel::Warn),
            "error" => Ok(LogLevel::Error),
            "fatal" => Ok(LogLevel::Fatal),
            _ => Err(format!(
                "log level '{s}' is not one of debug, info, warn, error, fatal"
            )),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Default)]
pub(crate) struct RosArgs {
    pub(crate) node_name: Option<String>,
    pub(crate) namespace: Option<String>,
    pub(crate) params_files: Vec<PathBuf>,
    /// `-p name:=value`, in command-line order (they override parameter files).
    pub(crate) params: Vec<(String, ParameterValue)>,
    pub(crate) remaps: Vec<Remap>,
    pub(crate) log_level: Option<LogLevel>,
    pub(crate) rosout: bool,
    pub(crate) stdout: bool,
    /// Arguments outside `--ros-args`.
    pub(crate) user: Vec<String>,
}

fn split_assign(s: &str) -> Option<(&str, &str)> {
    s.split_once(":=")
}

impl RosArgs {
    pub(crate) fn parse(args: &[String]) -> Result<RosArgs, String> {
        let mut out = RosArgs {
            rosout: true,
            stdout: true,
            ..Default::default()
        };
        let mut i = 0;
        let mut in_ros = false;
        let value = |i: &mut usize, flag: &str| -> Result<String, String> {
            *i += 1;
            args.get(*i)
                .cloned()
                .ok_or_else(|| format!("{flag} needs a value"))
        };
        while i < args.len() {
            let a = args[i].as_str();
            if !in_ros {
                if a == "--ros-args" {
                    in_ros = true;
                } else {
                    out.user.push(a.to_string());
                }
                i += 1;
                continue;
            }
            match a {
                "--ros-args" => {}
                "--" => in_ros = false,
                "-p" | "--param" => {
                    let v = value(&mut i, a)?;
                    let (name, text) = split_assign(&v)
                        .ok_or_else(|| format!("{a} '{v}': expected name:=value"))?;
                    // An empty value is the empty string (`-p urdf_path:=`).
                    let pv = if text.trim().is_empty() {
                        ParameterValue::String(String::new())
                    } else {
                        let yaml: yaml_serde::Value =
                            yaml_serde::from_str(text).map_err(|e| format!("{a} '{v}': {e}"))?;
                        yaml_value(&yaml).map_err(|e| format!("{a} '{v}': {e}"))?
                    };
                    out.params.push((name.to_string(), pv));
                }
                "--params-file" => out.params_files.push(PathBuf::from(value(&mut i, a)?)),
                "-r" | "--remap" => {
                    let v = value(&mut i, a)?;
                    let (lhs, to) =
                        split_assign(&v).ok_or_else(|| format!("{a} '{v}': expected from:=to"))?;
                    let (node, from) = match lhs.split_once(':') {
                        Some((n, f))
                            if !n.is_empty() && !n.starts_with('/') && !n.starts_with('~') =>
                        {
                            (Some(n.to_string()), f)
                        }
                        _ => (None, lhs),
                    };
                    match from {
                        "__node" | "__name" => out.node_name = Some(to.to_string()),
                        "__ns" => out.namespace = Some(to.to_string()),
                        _ => out.remaps.push(Remap {
                            node,
                            from: from.to_string(),
                            to: to.to_string(),
                        }),
                    }
                }
                "--log-level" => {
                    let v = value(&mut i, a)?;
                    let level = split_assign(&v).map_or(v.as_str(), |(_, l)| l);
                    out.log_level = Some(LogLevel::parse(level)?);
                }
                "--enable-rosout-logs" => out.rosout = true,
                "--disable-rosout-logs" => out.rosout = false,
                "--enable-stdout-logs" => out.stdout = true,
                "--disable-stdout-logs" => out.stdout = false,
                "--enable-external-lib-logs" | "--disable-external-lib-logs" => {}
                "-e" | "--enclave" | "--log-config-file" | "--log-file-name" => {
                    value(&mut i, a)?;
                }
                other => return Err(format!("unknown ROS argument '{other}'")),
            }
            i += 1;
        }
        Ok(out)
    }
}

/// How far discovery reaches (`ROS_AUTOMATIC_DISCOVERY_RANGE`, `ROS_LOCALHOST_ONLY`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum DiscoveryRange {
    /// Every interface (the Jazzy default, `SUBNET`).
    Subnet,
    /// Loopback only.
    Localhost,
    /// No automatic discovery: RustDDS cannot turn it off, so loopback only.
    Off,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct RosEnv {
    pub(crate) domain_id: u16,
    pub(crate) range: DiscoveryRange,
    pub(crate) static_peers: Vec<String>,
    pub(crate) distro: Option<String>,
}

impl RosEnv {
    pub(crate) fn from_vars(get: impl Fn(&str) -> Option<String>) -> Result<RosEnv, String> {
        let domain_id = match get("ROS_DOMAIN_ID").filter(|s| !s.trim().is_empty()) {
            None => 0,
            Some(s) => match s.trim().parse::<u16>() {
                Ok(d) if d <= 232 => d,
                _ => return Err(format!("ROS_DOMAIN_ID='{s}' is not a domain id (0 to 232)")),
            },
        };
        let range = match get("ROS_AUTOMATIC_DISCOVERY_RANGE")
            .map(|s| s.trim().to_ascii_uppercase())
            .filter(|s| !s.is_empty())
        {
            Some(r) => match r.as_str() {
                "SUBNET" | "SYSTEM_DEFAULT" => DiscoveryRange::Subnet,
                "LOCALHOST" => DiscoveryRange::Localhost,
                "OFF" => DiscoveryRange::Off,
                other => {
                    return Err(format!(
                        "ROS_AUTOMATIC_DISCOVERY_RANGE='{other}' is not one of SUBNET, LOCALHOST, OFF, SYSTEM_DEFAULT"
                    ));
                }
            },
            // Jazzy still honours the deprecated ROS_LOCALHOST_ONLY=1 when the range is unset.
            None if get("ROS_LOCALHOST_ONLY").is_some_and(|s| s.trim() == "1") => {
                DiscoveryRange::Localhost
            }
            None => DiscoveryRange::Subnet,
        };
        let static_peers = get("ROS_STATIC_PEERS")
            .map(|s| {
                s.split(';')
                    .map(str::trim)
                    .filter(|p| !p.is_empty())
                    .map(str::to_string)
                    .collect()
            })
            .unwrap_or_default();
        Ok(RosEnv {
            domain_id,
            range,
            static_peers,
            distro: get("ROS_DISTRO"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(str::to_string).collect()
    }

    #[test]
    fn ros_args_like_rcl() {
        let a = RosArgs::parse(&args(
            "--foo --ros-args -p gravity:=[0,0,-1.62] -p acceleration_source:=central --params-file f.yaml -r joint_states:=/js -r __node:=dyn -r __ns:=/robot --log-level debug -- bar",
        ))
        .unwrap();
        assert_eq!(a.user, vec!["--foo", "bar"]);
        assert_eq!(
            a.params[0],
            (
                "gravity".into(),
                ParameterValue::DoubleArray(vec![0.0, 0.0, -1.62])
            )
        );
        assert_eq!(
            a.params[1],
            (
                "acceleration_source".into(),
                ParameterValue::String("central".into())
            )
        );
        assert_eq!(a.params_files, vec![PathBuf::from("f.yaml")]);
        assert_eq!(
            a.remaps,
            vec![Remap {
                node: None,
                from: "joint_states".into(),
                to: "/js".into()
            }]
        );
        assert_eq!(
            (a.node_name.as_deref(), a.namespace.as_deref()),
            (Some("dyn"), Some("/robot"))
        );
        assert_eq!(a.log_level, Some(LogLevel::Debug));
        assert!(
            RosArgs::parse(&args("--ros-args --bogus"))
                .unwrap_err()
                .contains("unknown ROS argument")
        );
        assert!(
            RosArgs::parse(&args("--ros-args -p novalue"))
                .unwrap_err()
                .contains("name:=value")
        );
    }

    #[test]
    fn environment() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                pairs
                    .iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| v.to_string())
            }
        };
        let e = RosEnv::from_vars(env(&[
            ("ROS_DOMAIN_ID", "42"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "localhost"),
        ]))
        .unwrap();
        assert_eq!((e.domain_id, e.range), (42, DiscoveryRange::Localhost));
        assert_eq!(
            RosEnv::from_vars(env(&[("ROS_LOCALHOST_ONLY", "1")]))
                .unwrap()
                .range,
            DiscoveryRange::Localhost
        );
        assert_eq!(
            RosEnv::from_vars(env(&[])).unwrap().range,
            DiscoveryRange::Subnet
        );
        assert!(RosEnv::from_vars(env(&[("ROS_DOMAIN_ID", "300")])).is_err());
        assert_eq!(
            RosEnv::from_vars(env(&[("ROS_STATIC_PEERS", "192.168.0.2; host.local")]))
                .unwrap()
                .static_peers,
            vec!["192.168.0.2", "host.local"]
        );
    }
}
