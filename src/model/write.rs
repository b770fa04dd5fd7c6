//! A robot description rewritten in the other loop format: the loop-annotated URDF ⇄ URDF+
//! (docs/loop-annotation.md). The text is edited, not regenerated: links, joints, comments and
//! everything else stay byte for byte; only the loop description changes.

use std::ops::Range;

use super::annotation::{LoopFrame, LoopKind, NAMESPACE};
use super::urdf::{Description, Format, JointType, LinkTree};
use super::{MAX_RPY, ModelError};

/// `d` (read from `text`) written in `to`: the same tree, loops, actuated joints and couplings.
pub fn convert(text: &str, d: &Description, to: Format) -> Result<String, ModelError> {
    if d.format == to {
        return Ok(text.to_string());
    }
    if to == Format::Mjcf {
        return super::mjcf_write::to_mjcf(d);
    }
    if to == Format::Sdf {
        return Err(ModelError::at(
            &d.source,
            1,
            "loopdyn does not write SDF (it writes the loop-annotated URDF, URDF+ and MJCF)",
        ));
    }
    if matches!(d.format, Format::Mjcf | Format::Sdf) {
        // No URDF text to edit: the URDF is written whole, then edited as any other.
        let urdf = urdf_text(d)?;
        let back = Description::from_str(&urdf, &format!("{} (written as URDF)", d.source))?;
        return convert(&urdf, &back, to);
    }
    let doc = roxmltree::Document::parse(text)
        .map_err(|e| ModelError::at(&d.source, e.pos().row, format!("malformed XML: {e}")))?;
    let root = doc.root_element();
    let mut edits: Vec<(Range<usize>, String)> = Vec::new();
    let block = match to {
        Format::UrdfPlus => {
            for n in root.children().filter(|n| {
                n.is_element()
                    && n.tag_name().namespace() == Some(NAMESPACE)
                    && !matches!(n.tag_name().name(), "reference" | "drive")
            }) {
                edits.push((whole_lines(text, n.range()), String::new()));
            }
            let actuated: Vec<&str> = match &d.annotation.actuated {
                Some((names, _)) => names.iter().map(String::as_str).collect(),
                None => {
                    let coupled: Vec<&str> = d
                        .annotation
                        .couplings
                        .iter()
                        .map(|c| c.joint.as_str())
                        .collect();
                    d.joints
                        .iter()
                        .filter(|j| j.kind != JointType::Fixed && j.mimic.is_none())
                        .map(|j| j.name.as_str())
                        .filter(|j| !coupled.contains(j))
                        .collect()
                }
            };
            for n in root.children().filter(|n| is(n, "joint")) {
                let name = n.attribute("name").unwrap_or("");
                let moving = d
                    .joints
                    .iter()
                    .any(|j| j.name == name && j.kind != JointType::Fixed);
                if moving && !actuated.contains(&name) {
                    let at = n.range().start + "<joint".len();
                    edits.push((at..at, " independent=\"false\"".into()));
                }
            }
            urdf_plus_block(d, &actuated)?
        }
        Format::Urdf => {
            for n in root
                .children()
                .filter(|n| is(n, "loop") || is(n, "coupling"))
            {
                edits.push((whole_lines(text, n.range()), String::new()));
            }
            for n in root.children().filter(|n| is(n, "joint")) {
                if let Some(a) = n
                    .attributes()
                    .find(|a| a.name() == "independent" && a.namespace().is_none())
                {
                    let r = a.range();
                    // With the blank before it.
                    let start = text[..r.start].trim_end().len();
                    edits.push((start..r.end, String::new()));
                }
            }
            let prefix = match root.lookup_prefix(NAMESPACE) {
                Some(p) => p.to_string(),
                None => {
                    if root.lookup_namespace_uri(Some("loop")).is_some() {
                        return Err(ModelError::at(
                            &d.source,
                            1,
                            "the prefix 'loop' is bound to another namespace: cannot add loopdyn's",
                        ));
                    }
                    let at = root.range().start + "<robot".len();
                    edits.push((at..at, format!(" xmlns:loop=\"{NAMESPACE}\"")));
                    "loop".to_string()
                }
            };
            loop_urdf_block(d, &prefix)?
        }
        Format::Mjcf | Format::Sdf => unreachable!("written above"),
    };
    // The new elements go where <robot> closes.
    let end = root.range().end;
    let close = text[..end].rfind("</").unwrap_or(end);
    edits.push((close..close, block));
    Ok(apply(text, edits))
}

/// `text` with `edits` (byte ranges and their new text, none overlapping) made, the last first.
fn apply(text: &str, mut edits: Vec<(Range<usize>, String)>) -> String {
    edits.sort_by_key(|(r, _)| std::cmp::Reverse((r.start, r.end)));
    let mut out = text.to_string();
    for (r, s) in edits {
        out.replace_range(r, &s);
    }
    out
}

fn is(n: &roxmltree::Node, tag: &str) -> bool {
    n.is_element() && n.tag_name().name() == tag && n.tag_name().namespace().is_none()
}

/// `r` widened to its whole lines when nothing else is on them.
fn whole_lines(text: &str, r: Range<usize>) -> Range<usize> {
    let line_start = text[..r.start].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[r.end..]
        .find('\n')
        .map_or(text.len(), |i| r.end + i + 1);
    if text[line_start..r.start].trim().is_empty() && text[r.end..line_end].trim().is_empty() {
        line_start..line_end
    } else {
        r
    }
}

/// `v` as an XML attribute value (whitespace other than blanks as references, which reading
/// would otherwise turn into blanks).
pub(super) fn esc(v: &str) -> String {
    v.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\t', "&#9;")
        .replace('\n', "&#10;")
        .replace('\r', "&#13;")
}

/// `v` as the text of an XML comment, which may not hold `--` or end in `-`.
pub(super) fn comment(v: &str) -> String {
    let mut s = v.replace('-', "- ");
    while s.ends_with(' ') {
        s.pop();
    }
    if s.ends_with('-') {
        s.push(' ');
    }
    s
}

fn triple(v: [f64; 3]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

fn frame_attrs(f: &LoopFrame) -> String {
    format!("xyz=\"{}\" rpy=\"{}\"", triple(f.xyz), triple(f.rpy))
}

fn kind_name(k: LoopKind) -> &'static str {
    match k {
        LoopKind::Revolute => "revolute",
        LoopKind::Prismatic => "prismatic",
        LoopKind::Spherical => "spherical",
        LoopKind::Fixed => "fixed",
    }
}

fn loop_urdf_block(d: &Description, p: &str) -> Result<String, ModelError> {
    let a = &d.annotation;
    let mut s = String::new();
    for l in &a.loops {
        s += &format!(
            "  <{p}:loop_joint name=\"{}\" type=\"{}\">\n    <{p}:parent link=\"{}\" {}/>\n    <{p}:child link=\"{}\" {}/>\n    <{p}:axis xyz=\"{}\"/>\n  </{p}:loop_joint>\n",
            esc(&l.name),
            kind_name(l.kind),
            esc(&l.parent.link),
            frame_attrs(&l.parent),
            esc(&l.child.link),
            frame_attrs(&l.child),
            triple(l.axis)
        );
    }
    if let Some((names, line)) = &a.actuated {
        if let Some(n) = names.iter().find(|n| n.chars().any(char::is_whitespace)) {
            return Err(ModelError::at(
                &d.source,
                *line,
                format!("joint '{n}' has a blank in its name: <loop:actuated> cannot list it"),
            ));
        }
        s += &format!("  <{p}:actuated joints=\"{}\"/>\n", esc(&names.join(" ")));
    }
    for c in &a.couplings {
        s += &format!(
            "  <{p}:coupling joint=\"{}\" offset=\"{}\">\n",
            esc(&c.joint),
            c.offset
        );
        for (j, k) in &c.terms {
            s += &format!("    <{p}:term joint=\"{}\" coefficient=\"{k}\"/>\n", esc(j));
        }
        s += &format!("  </{p}:coupling>\n");
    }
    Ok(s)
}

/// `d` as a loop-annotated URDF, written whole (for a description read from another format).
fn urdf_text(d: &Description) -> Result<String, ModelError> {
    let mut s = format!(
        "<?xml version=\"1.0\"?>\n<!-- {} written by loopdyn convert from {} ({}). -->\n<robot name=\"{}\" xmlns:loop=\"{NAMESPACE}\">\n",
        comment(&d.name),
        comment(&d.source),
        d.format,
        esc(&d.name)
    );
    for l in &d.links {
        match &l.inertial {
            None => s += &format!("  <link name=\"{}\"/>\n", esc(&l.name)),
            Some(i) => {
                let [xx, xy, xz, yy, yz, zz] = i.inertia;
                s += &format!(
                    "  <link name=\"{}\">\n    <inertial>\n      <origin xyz=\"{}\" rpy=\"{}\"/>\n      <mass value=\"{}\"/>\n      <inertia ixx=\"{xx}\" ixy=\"{xy}\" ixz=\"{xz}\" iyy=\"{yy}\" iyz=\"{yz}\" izz=\"{zz}\"/>\n    </inertial>\n  </link>\n",
                    esc(&l.name),
                    triple(i.xyz),
                    triple(i.rpy),
                    i.mass
                );
            }
        }
    }
    for j in &d.joints {
        let kind = match (j.kind, j.limit.position) {
            (JointType::Revolute, Some(_)) => "revolute",
            (JointType::Revolute, None) => "continuous",
            (JointType::Prismatic, _) => "prismatic",
            (JointType::Fixed, _) => "fixed",
        };
        s += &format!(
            "  <joint name=\"{}\" type=\"{kind}\">\n    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n    <origin xyz=\"{}\" rpy=\"{}\"/>\n",
            esc(&j.name),
            esc(&d.links[j.parent].name),
            esc(&d.links[j.child].name),
            triple(j.xyz),
            triple(j.rpy)
        );
        if j.kind != JointType::Fixed {
            s += &format!("    <axis xyz=\"{}\"/>\n", triple(j.axis));
            if let Some((lo, hi)) = j.limit.position {
                let v = j.limit.velocity.unwrap_or(0.0);
                s += &format!(
                    "    <limit lower=\"{lo}\" upper=\"{hi}\" effort=\"0\" velocity=\"{v}\"/>\n"
                );
            }
            let [viscous, coulomb, ..] = j.drive.values;
            if j.drive.stated[0] || j.drive.stated[1] {
                s += &format!("    <dynamics damping=\"{viscous}\" friction=\"{coulomb}\"/>\n");
            }
        }
        if let Some(m) = &j.mimic {
            s += &format!(
                "    <mimic joint=\"{}\" multiplier=\"{}\" offset=\"{}\"/>\n",
                esc(&m.joint),
                m.multiplier,
                m.offset
            );
        }
        s += "  </joint>\n";
    }
    s += &loop_urdf_block(d, "loop")?;
    if !d.annotation.reference.is_empty() {
        s += "  <loop:reference>\n";
        for (j, v, _) in &d.annotation.reference {
            s += &format!("    <loop:position joint=\"{}\" value=\"{v}\"/>\n", esc(j));
        }
        s += "  </loop:reference>\n";
    }
    for j in &d.joints {
        let [_, _, armature, offset] = j.drive.values;
        if j.drive.stated[2] || j.drive.stated[3] {
            s += &format!(
                "  <loop:drive joint=\"{}\" armature=\"{armature}\" offset=\"{offset}\"/>\n",
                esc(&j.name)
            );
        }
    }
    s += "</robot>\n";
    Ok(s)
}

fn urdf_plus_block(d: &Description, actuated: &[&str]) -> Result<String, ModelError> {
    let a = &d.annotation;
    let mut s = String::new();
    let mut names: Vec<String> = a.loops.iter().map(|l| l.name.clone()).collect();
    for l in &a.loops {
        if l.parent
            .rpy
            .iter()
            .chain(&l.child.rpy)
            .any(|v| v.abs() > MAX_RPY)
        {
            return Err(ModelError::at(
                &d.source,
                l.line,
                format!(
                    "loop joint '{}': an rpy beyond ±{MAX_RPY:e} rad, which a URDF+ <origin> cannot have",
                    l.name
                ),
            ));
        }
        if l.kind == LoopKind::Spherical {
            return Err(ModelError::at(
                &d.source,
                l.line,
                format!(
                    "loop joint '{}' is spherical: URDF+ has no spherical loop",
                    l.name
                ),
            ));
        }
        s += &format!(
            "  <loop name=\"{}\" type=\"{}\">\n    <predecessor link=\"{}\"><origin {}/></predecessor>\n    <successor link=\"{}\"><origin {}/></successor>\n    <axis xyz=\"{}\"/>\n  </loop>\n",
            esc(&l.name),
            kind_name(l.kind),
            esc(&l.parent.link),
            frame_attrs(&l.parent),
            esc(&l.child.link),
            frame_attrs(&l.child),
            triple(l.axis)
        );
    }
    // A URDF+ coupling is ratio · Σ q (common ancestor → predecessor) = Σ q (→ successor).
    let tree = LinkTree::new(d.links.len(), &d.joints);
    for c in &a.couplings {
        let fail = |why: &str| {
            ModelError::at(
                &d.source,
                c.line,
                format!(
                    "the coupling of '{}' cannot be written in URDF+: {why}",
                    c.joint
                ),
            )
        };
        if c.offset != 0.0 {
            return Err(fail("it has an offset"));
        }
        let ratio = match c.terms.first() {
            Some(&(_, k)) if c.terms.iter().all(|t| t.1 == k) => k,
            _ => return Err(fail("its terms need one common coefficient (the ratio)")),
        };
        let joint = |n: &str| d.joint(n).ok_or_else(|| fail("it names an unknown joint"));
        let dep = joint(&c.joint)?;
        if let Some((n, _)) = c
            .terms
            .iter()
            .find(|(n, _)| !actuated.contains(&n.as_str()))
        {
            return Err(fail(&format!(
                "its term '{n}' is not an actuated joint (a URDF+ coupling fixes its one dependent joint from independent ones)"
            )));
        }
        let terms: Vec<usize> = c
            .terms
            .iter()
            .map(|(n, _)| joint(n))
            .collect::<Result<_, _>>()?;
        // The predecessor: the link of the term joint below all the others.
        let pred = terms
            .iter()
            .map(|&k| d.joints[k].child)
            .find(|&l| {
                let up = tree.ancestors(l);
                terms.iter().all(|&k| up.contains(&d.joints[k].child))
            })
            .ok_or_else(|| fail("its joints are not on one branch"))?;
        let succ = d.joints[dep].child;
        let nca = tree.common_ancestor(pred, succ);
        let mut on_pred = tree.path(pred, nca);
        on_pred.sort_unstable();
        let mut want = terms.clone();
        want.sort_unstable();
        if on_pred != want || tree.path(succ, nca) != [dep] {
            return Err(fail(
                "its terms are not the joints from a common link down to one link, nor is its joint alone on the other side",
            ));
        }
        let mut name = format!("{}_coupling", c.joint);
        while names.contains(&name) {
            name.push('_');
        }
        names.push(name.clone());
        s += &format!(
            "  <coupling name=\"{}\" type=\"rolling\">\n    <predecessor link=\"{}\"/>\n    <successor link=\"{}\"/>\n    <ratio value=\"{ratio}\"/>\n  </coupling>\n",
            esc(&name),
            esc(&d.links[pred].name),
            esc(&d.links[succ].name)
        );
    }
    Ok(s)
}

#[cfg(feature = "cli")]
/// A link's new inertial: mass, centre of mass (link frame), inertia about it in link axes
/// `[ixx, ixy, ixz, iyy, iyz, izz]`.
pub(crate) struct NewInertial {
    pub(crate) link: usize,
    pub(crate) mass: f64,
    pub(crate) com: [f64; 3],
    pub(crate) inertia: [f64; 6],
}

/// `text` (read as `d`) with new values: each `links` entry's `<inertial>` replaced (added
/// where it has none), each moving joint's `<dynamics>` set to `drives[joint]` (viscous,
/// Coulomb) and its `<loop:drive>` to the armature and, for an actuated joint, the offset.
/// Everything else stays byte for byte.
#[cfg(feature = "cli")]
pub(crate) fn with_values(
    text: &str,
    d: &Description,
    links: &[NewInertial],
    drives: &[(usize, [f64; 4], bool)],
) -> Result<String, ModelError> {
    let doc = roxmltree::Document::parse(text)
        .map_err(|e| ModelError::at(&d.source, e.pos().row, format!("malformed XML: {e}")))?;
    let root = doc.root_element();
    let mut edits: Vec<(Range<usize>, String)> = Vec::new();
    let indent = |n: &roxmltree::Node| {
        let start = n.range().start;
        let line = text[..start].rfind('\n').map_or(0, |i| i + 1);
        let pad = &text[line..start];
        if pad.trim().is_empty() {
            pad.to_string()
        } else {
            String::new()
        }
    };
    for new in links {
        let name = &d.links[new.link].name;
        let node = root
            .children()
            .find(|n| is(n, "link") && n.attribute("name") == Some(name))
            .expect("the description's links are the text's");
        let inner = format!("{}  ", indent(&node));
        let [xx, xy, xz, yy, yz, zz] = new.inertia;
        let inertial = format!(
            "<inertial>\n{inner}  <origin xyz=\"{}\" rpy=\"0 0 0\"/>\n{inner}  <mass value=\"{}\"/>\n{inner}  <inertia ixx=\"{xx}\" ixy=\"{xy}\" ixz=\"{xz}\" iyy=\"{yy}\" iyz=\"{yz}\" izz=\"{zz}\"/>\n{inner}</inertial>",
            triple(new.com),
            new.mass
        );
        match node.children().find(|n| is(n, "inertial")) {
            Some(old) => edits.push((old.range(), inertial)),
            None => insert_child(text, &node, &inner, &inertial, &mut edits),
        }
    }
    for &(joint, [viscous, coulomb, _, _], _) in drives {
        let name = &d.joints[joint].name;
        let node = root
            .children()
            .find(|n| is(n, "joint") && n.attribute("name") == Some(name))
            .expect("the description's joints are the text's");
        let dynamics = format!("<dynamics damping=\"{viscous}\" friction=\"{coulomb}\"/>");
        match node.children().find(|n| is(n, "dynamics")) {
            Some(old) => edits.push((old.range(), dynamics)),
            None => {
                let inner = format!("{}  ", indent(&node));
                insert_child(text, &node, &inner, &dynamics, &mut edits)
            }
        }
    }
    // The drives' annotation, all at the end: the old elements go.
    for n in root.children().filter(|n| {
        n.is_element()
            && n.tag_name().namespace() == Some(NAMESPACE)
            && n.tag_name().name() == "drive"
    }) {
        edits.push((whole_lines(text, n.range()), String::new()));
    }
    let prefix = match root.lookup_prefix(NAMESPACE) {
        Some(p) => p.to_string(),
        None => {
            let at = root.range().start + "<robot".len();
            edits.push((at..at, format!(" xmlns:loop=\"{NAMESPACE}\"")));
            "loop".to_string()
        }
    };
    let mut block = String::new();
    for &(joint, [_, _, armature, offset], actuated) in drives {
        let offset = if actuated {
            format!(" offset=\"{offset}\"")
        } else {
            String::new()
        };
        block += &format!(
            "  <{prefix}:drive joint=\"{}\" armature=\"{armature}\"{offset}/>\n",
            esc(&d.joints[joint].name)
        );
    }
    let end = root.range().end - "</robot>".len();
    let line = text[..end].rfind('\n').map_or(end, |i| i + 1);
    let at = if text[line..end].trim().is_empty() {
        line
    } else {
        end
    };
    edits.push((at..at, block));
    Ok(apply(text, edits))
}

#[cfg(feature = "cli")]
/// `child` inserted as the last child of `node` (a self-closing `<x/>` opened first).
fn insert_child(
    text: &str,
    node: &roxmltree::Node,
    inner: &str,
    child: &str,
    edits: &mut Vec<(Range<usize>, String)>,
) {
    let r = node.range();
    if text[..r.end].ends_with("/>") {
        let open = text[r.start..r.end - 2].trim_end();
        let tag = node.tag_name().name();
        let outer = &inner[..inner.len().saturating_sub(2)];
        edits.push((r, format!("{open}>\n{inner}{child}\n{outer}</{tag}>")));
    } else {
        let close = r.end - format!("</{}>", node.tag_name().name()).len();
        let line = text[..close].rfind('\n').map_or(close, |i| i + 1);
        if text[line..close].trim().is_empty() {
            edits.push((line..line, format!("{inner}{child}\n")));
        } else {
            edits.push((close..close, child.to_string()));
        }
    }
}
