//! Generates the message types from the `.msg` files (the single source of truth): a Rust struct
//! per message, field for field and in order (so serde's CDR encoding is the ROS 2 wire format),
//! its constants, and the `ros2msg` schema text MCAP bags embed (the message's own definition,
//! then each dependency after a line of 80 `=` and `MSG: pkg/Type`, as rosbag2 writes it).
//!
//! `msg/msg/*.msg` is the `preshape_msgs` package; `msg/standard/<pkg>/*.msg` are the standard
//! ROS 2 types the node uses.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::Path;

#[derive(Debug, Clone)]
struct Field {
    ty: FieldType,
    name: String,
    default: Option<String>,
}

#[derive(Debug, Clone)]
struct FieldType {
    /// Primitive name, or (package, message).
    base: Base,
    array: Array,
    /// N of `string<=N` (0: unbounded).
    string_capacity: usize,
}

#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
enum Base {
    Primitive(String),
    Message(String, String),
}

#[derive(Debug, Clone, PartialEq)]
enum Array {
    None,
    Unbounded,
    Bounded(usize),
    Fixed(usize),
}

#[derive(Debug)]
struct Msg {
    package: String,
    /// `msg`, or `srv` / `action` for the parts of a service or an action.
    kind: &'static str,
    /// `Type`, or `Type_Request`, `Type_Goal`...: the ROS 2 name of a part.
    name: String,
    text: String,
    fields: Vec<Field>,
    constants: Vec<(String, String, String)>,
}

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
    "uint64", "float32", "float64", "string", "wstring",
];

fn rust_primitive(p: &str) -> &'static str {
    match p {
        "bool" => "bool",
        "byte" | "char" | "uint8" => "u8",
        "int8" => "i8",
        "int16" => "i16",
        "uint16" => "u16",
        "int32" => "i32",
        "uint32" => "u32",
        "int64" => "i64",
        "uint64" => "u64",
        "float32" => "f32",
        "float64" => "f64",
        _ => "String",
    }
}

fn parse_type(raw: &str, package: &str, known: &BTreeSet<(String, String)>) -> FieldType {
    let (base, array) = match raw.find('[') {
        Some(i) => {
            let inner = &raw[i + 1..raw.len() - 1];
            let array = if inner.is_empty() {
                Array::Unbounded
            } else if let Some(n) = inner.strip_prefix("<=") {
                Array::Bounded(n.parse().unwrap_or_else(|_| panic!("bad bound in {raw}")))
            } else {
                Array::Fixed(
                    inner
                        .parse()
                        .unwrap_or_else(|_| panic!("bad array size in {raw}")),
                )
            };
            (&raw[..i], array)
        }
        None => (raw, Array::None),
    };
    // Bounded strings (string<=N) are strings; their bound counts in the type hash.
    let (base, string_capacity) = match base.split_once("<=") {
        Some((b, n)) => (
            b,
            n.parse().unwrap_or_else(|_| panic!("bad bound in {raw}")),
        ),
        None => (base, 0),
    };
    let base = if PRIMITIVES.contains(&base) {
        Base::Primitive(base.to_string())
    } else if let Some((pkg, name)) = base.split_once('/') {
        let name = name.rsplit('/').next().unwrap();
        Base::Message(pkg.to_string(), name.to_string())
    } else if known.contains(&(package.to_string(), base.to_string())) {
        Base::Message(package.to_string(), base.to_string())
    } else if base == "Header" {
        Base::Message("std_msgs".into(), "Header".into())
    } else {
        panic!("unknown type {base} in package {package}")
    };
    FieldType {
        base,
        array,
        string_capacity,
    }
}

fn parse(
    package: &str,
    kind: &'static str,
    name: &str,
    text: &str,
    known: &BTreeSet<(String, String)>,
) -> Msg {
    let mut fields = Vec::new();
    let mut constants = Vec::new();
    for line in text.lines() {
        let line = match line.find('#') {
            Some(i) => &line[..i],
            None => line,
        }
        .trim();
        if line.is_empty() {
            continue;
        }
        let (ty, rest) = line
            .split_once(char::is_whitespace)
            .unwrap_or_else(|| panic!("bad line in {package}/{name}: {line}"));
        let rest = rest.trim();
        if let Some((cname, value)) = rest.split_once('=') {
            constants.push((
                ty.to_string(),
                cname.trim().to_string(),
                value.trim().to_string(),
            ));
            continue;
        }
        let mut it = rest.split_whitespace();
        let fname = it.next().unwrap().to_string();
        let default = it.next().map(str::to_string);
        fields.push(Field {
            ty: parse_type(ty, package, known),
            name: fname,
            default,
        });
    }
    Msg {
        package: package.into(),
        kind,
        name: name.into(),
        text: text.to_string(),
        fields,
        constants,
    }
}

fn rust_type(t: &FieldType, msgs: &BTreeMap<(String, String), Msg>) -> String {
    let base = match &t.base {
        Base::Primitive(p) => rust_primitive(p).to_string(),
        Base::Message(pkg, name) => {
            // A part of an action or a service is in its kind's module, without underscores.
            let kind = msgs
                .get(&(pkg.clone(), name.clone()))
                .map_or("msg", |m| m.kind);
            let name = name.replace('_', "");
            format!("crate::wire::msgs::{pkg}::{kind}::{name}")
        }
    };
    match t.array {
        Array::None => base,
        Array::Unbounded | Array::Bounded(_) => format!("Vec<{base}>"),
        Array::Fixed(n) => format!("[{base}; {n}]"),
    }
}

fn ident(name: &str) -> String {
    match name {
        "type" | "struct" | "enum" | "fn" | "mod" | "ref" | "self" | "use" | "match" | "loop"
        | "move" | "box" => {
            format!("r#{name}")
        }
        _ => name.to_string(),
    }
}

fn deps(
    msgs: &BTreeMap<(String, String), Msg>,
    key: &(String, String),
    out: &mut Vec<(String, String)>,
) {
    for f in &msgs[key].fields {
        if let Base::Message(p, n) = &f.ty.base {
            let k = (p.clone(), n.clone());
            if !out.contains(&k) {
                out.push(k.clone());
                deps(msgs, &k, out);
            }
        }
    }
}

/// (package, kind, name, text); a service's or an action's parts are messages of their own,
/// named as ROS 2 names them (`Type_Request`, `Type_Goal`...).
type File = (String, &'static str, String, String);

fn main() {
    // msg/ stays at the repository root: it is the preshape_msgs ROS package that colcon builds.
    let msg_root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../msg");
    println!("cargo:rerun-if-changed={}", msg_root.display());
    let files = message_files(&msg_root);
    let known: BTreeSet<(String, String)> = files
        .iter()
        .map(|(p, _, n, _)| (p.clone(), n.clone()))
        .collect();
    let msgs: BTreeMap<(String, String), Msg> = files
        .iter()
        .map(|(p, k, n, t)| ((p.clone(), n.clone()), parse(p, k, n, t, &known)))
        .collect();
    let out_dir = Path::new(&std::env::var("OUT_DIR").unwrap()).to_path_buf();
    std::fs::write(out_dir.join("msgs.rs"), types(&msgs)).unwrap();
    std::fs::write(out_dir.join("known_types.rs"), dispatch(&msgs)).unwrap();
}

/// Every message, service and action file: `msg/msg/` is `preshape_msgs`, each folder of
/// `msg/standard/` a standard package.
fn message_files(msg_root: &Path) -> Vec<File> {
    let mut files: Vec<File> = Vec::new();
    read_package(&msg_root.join("msg"), "preshape_msgs", &mut files);
    let mut pkgs: Vec<_> = std::fs::read_dir(msg_root.join("standard"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    pkgs.sort();
    for p in pkgs {
        let pkg = p.file_name().unwrap().to_string_lossy().into_owned();
        read_package(&p, &pkg, &mut files);
    }
    files
}

fn read_package(dir: &Path, pkg: &str, files: &mut Vec<File>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        let name = p.file_stem().unwrap().to_string_lossy().into_owned();
        let (kind, parts): (&'static str, &[&str]) = match p.extension().and_then(|e| e.to_str()) {
            Some("msg") => ("msg", &[""]),
            Some("srv") => ("srv", &["_Request", "_Response"]),
            Some("action") => ("action", &["_Goal", "_Result", "_Feedback"]),
            _ => continue,
        };
        let text = std::fs::read_to_string(&p).unwrap();
        // Parts are split by `---` lines; an empty request starts the file with one.
        let mut sections = vec![String::new()];
        for line in text.lines() {
            match line.trim_end() == "---" {
                true => sections.push(String::new()),
                false => {
                    let last = sections.last_mut().unwrap();
                    last.push_str(line);
                    last.push('\n');
                }
            }
        }
        assert_eq!(sections.len(), parts.len(), "{}: parts", p.display());
        for (part, body) in parts.iter().zip(sections) {
            files.push((pkg.to_string(), kind, format!("{name}{part}"), body));
        }
        if kind == "action" {
            files.extend(action_parts(pkg, &name));
        }
    }
}

/// The parts of action `name` that rcl_action makes of its goal, result and feedback: the
/// message on its feedback topic and the requests and responses of its goal and result services
/// (the cancel service is action_msgs/srv/CancelGoal).
fn action_parts(pkg: &str, name: &str) -> Vec<File> {
    let uuid = "unique_identifier_msgs/UUID goal_id\n";
    [
        (
            "FeedbackMessage",
            format!("{uuid}{name}_Feedback feedback\n"),
        ),
        ("SendGoal_Request", format!("{uuid}{name}_Goal goal\n")),
        (
            "SendGoal_Response",
            "bool accepted\nbuiltin_interfaces/Time stamp\n".into(),
        ),
        ("GetResult_Request", uuid.to_string()),
        (
            "GetResult_Response",
            format!("int8 status\n{name}_Result result\n"),
        ),
    ]
    .into_iter()
    .map(|(part, text)| (pkg.to_string(), "action", format!("{name}_{part}"), text))
    .collect()
}

/// The Rust types, a module per package and kind.
fn types(msgs: &BTreeMap<(String, String), Msg>) -> String {
    let mut out = String::from("// Generated by build.rs from msg/; do not edit.\n");
    let mut by_pkg: BTreeMap<(&str, &str), Vec<&Msg>> = BTreeMap::new();
    for m in msgs.values() {
        by_pkg.entry((&m.package, m.kind)).or_default().push(m);
    }
    let mut open_pkg = "";
    for ((pkg, kind), list) in by_pkg {
        if pkg != open_pkg {
            if !open_pkg.is_empty() {
                writeln!(out, "}}").unwrap();
            }
            writeln!(out, "pub mod {pkg} {{").unwrap();
            open_pkg = pkg;
        }
        writeln!(out, "pub mod {kind} {{").unwrap();
        for m in list {
            write_message(&mut out, m, msgs);
        }
        writeln!(out, "}}").unwrap();
    }
    if !open_pkg.is_empty() {
        writeln!(out, "}}").unwrap();
    }
    out
}

/// One message: its struct, its `Default` where fields have defaults, its constants, and its
/// ROS 2 name and definition.
fn write_message(out: &mut String, m: &Msg, msgs: &BTreeMap<(String, String), Msg>) {
    // `GraspPlanning_Request` is `GraspPlanningRequest` in Rust.
    let rust_name = m.name.replace('_', "");
    let has_defaults = m.fields.iter().any(|f| f.default.is_some());
    let derive_default = if has_defaults { "" } else { "Default, " };
    writeln!(
        out,
        "#[derive(Debug, Clone, {derive_default}PartialEq, serde::Serialize, serde::Deserialize)]"
    )
    .unwrap();
    writeln!(out, "pub struct {rust_name} {{").unwrap();
    for f in &m.fields {
        let bytes = f.ty.base == Base::Primitive("uint8".into())
            || f.ty.base == Base::Primitive("byte".into());
        if bytes && matches!(f.ty.array, Array::Unbounded | Array::Bounded(_)) {
            writeln!(out, "    #[serde(with = \"serde_bytes\")]").unwrap();
        }
        writeln!(
            out,
            "    pub {}: {},",
            ident(&f.name),
            rust_type(&f.ty, msgs)
        )
        .unwrap();
    }
    writeln!(out, "}}").unwrap();
    if has_defaults {
        write_default(out, &rust_name, m);
    }
    writeln!(out, "impl {rust_name} {{").unwrap();
    for (ty, name, value) in &m.constants {
        let rt = rust_primitive(ty);
        if rt == "String" {
            writeln!(out, "    pub const {name}: &'static str = {value:?};").unwrap();
        } else {
            writeln!(out, "    pub const {name}: {rt} = {value};").unwrap();
        }
    }
    writeln!(out, "}}").unwrap();
    writeln!(out, "impl ros2_client::Message for {rust_name} {{}}").unwrap();
    writeln!(
        out,
        "impl crate::wire::msgs::RosMessage for {rust_name} {{\n    const TYPE_NAME: &'static str = \"{}/{}/{}\";\n    const DEFINITION: &'static str = {:?};\n    const TYPE_DESCRIPTION: &'static str = {:?};\n}}",
        m.package, m.kind, m.name, definition(m, msgs), type_description(m, msgs)
    )
    .unwrap();
}

fn write_default(out: &mut String, rust_name: &str, m: &Msg) {
    writeln!(
        out,
        "impl Default for {rust_name} {{ fn default() -> Self {{ Self {{"
    )
    .unwrap();
    for f in &m.fields {
        match &f.default {
            Some(v) if matches!(&f.ty.base, Base::Primitive(p) if p.starts_with("float")) => {
                let v = if v.contains('.') {
                    v.clone()
                } else {
                    format!("{v}.0")
                };
                writeln!(out, "    {}: {v},", ident(&f.name)).unwrap();
            }
            Some(v) => writeln!(out, "    {}: {v},", ident(&f.name)).unwrap(),
            None => writeln!(out, "    {}: Default::default(),", ident(&f.name)).unwrap(),
        }
    }
    writeln!(out, "}} }} }}").unwrap();
}

/// The `ros2msg` schema text MCAP bags embed: the message's own definition, then each
/// dependency after a line of 80 `=` and `MSG: pkg/Type`, as rosbag2 writes it.
fn definition(m: &Msg, msgs: &BTreeMap<(String, String), Msg>) -> String {
    let mut dep_list = Vec::new();
    deps(msgs, &(m.package.clone(), m.name.clone()), &mut dep_list);
    let mut definition = m.text.trim_end().to_string();
    for (p, n) in &dep_list {
        definition.push_str(&format!(
            "\n{}\nMSG: {p}/{n}\n{}",
            "=".repeat(80),
            msgs[&(p.clone(), n.clone())].text.trim_end()
        ));
    }
    definition.push('\n');
    definition
}

/// REP 2011's hashable type description of `m`, as JSON the way Python's `json.dumps` writes it
/// (separators `", "` and `": "`), which the RIHS01 type hash is the SHA-256 of: the type's
/// fields, then every type it refers to, sorted by name. Default values and constants are not
/// part of it.
fn type_description(m: &Msg, msgs: &BTreeMap<(String, String), Msg>) -> String {
    let mut refs = Vec::new();
    deps(msgs, &(m.package.clone(), m.name.clone()), &mut refs);
    let mut refs: Vec<(String, &Msg)> = refs
        .iter()
        .map(|(p, n)| {
            let r = &msgs[&(p.clone(), n.clone())];
            (format!("{p}/{}/{n}", r.kind), r)
        })
        .collect();
    refs.sort_by(|a, b| a.0.cmp(&b.0));
    let refs: Vec<String> = refs
        .iter()
        .map(|(name, r)| struct_json(name, r, msgs))
        .collect();
    let own = format!("{}/{}/{}", m.package, m.kind, m.name);
    format!(
        "{{\"type_description\": {}, \"referenced_type_descriptions\": [{}]}}",
        struct_json(&own, m, msgs),
        refs.join(", ")
    )
}

fn struct_json(name: &str, m: &Msg, msgs: &BTreeMap<(String, String), Msg>) -> String {
    let mut fields: Vec<String> = m
        .fields
        .iter()
        .map(|f| {
            let (id, capacity, strings, nested) = type_id(&f.ty, msgs);
            field_json(&f.name, id, capacity, strings, &nested)
        })
        .collect();
    // An empty message has one member in every ROS 2 type system.
    if fields.is_empty() {
        fields.push(field_json(
            "structure_needs_at_least_one_member",
            3,
            0,
            0,
            "",
        ));
    }
    format!(
        "{{\"type_name\": \"{name}\", \"fields\": [{}]}}",
        fields.join(", ")
    )
}

fn field_json(name: &str, id: usize, capacity: usize, strings: usize, nested: &str) -> String {
    format!(
        "{{\"name\": \"{name}\", \"type\": {{\"type_id\": {id}, \"capacity\": {capacity}, \
         \"string_capacity\": {strings}, \"nested_type_name\": \"{nested}\"}}}}"
    )
}

/// type_description_interfaces/FieldType's id of a field type (arrays +48, bounded sequences
/// +96, sequences +144), its capacity, its string capacity and its nested type's name.
fn type_id(t: &FieldType, msgs: &BTreeMap<(String, String), Msg>) -> (usize, usize, usize, String) {
    let (step, capacity) = match t.array {
        Array::None => (0, 0),
        Array::Fixed(n) => (48, n),
        Array::Bounded(n) => (96, n),
        Array::Unbounded => (144, 0),
    };
    match &t.base {
        Base::Message(p, n) => {
            // A part of an action or a service is named by its kind (`pkg/action/Type_Feedback`).
            let kind = msgs.get(&(p.clone(), n.clone())).map_or("msg", |m| m.kind);
            (step + 1, capacity, 0, format!("{p}/{kind}/{n}"))
        }
        Base::Primitive(s) if s == "string" && t.string_capacity > 0 => {
            (step + 21, capacity, t.string_capacity, String::new())
        }
        Base::Primitive(p) => (step + primitive_id(p), capacity, 0, String::new()),
    }
}

fn primitive_id(p: &str) -> usize {
    match p {
        "int8" => 2,
        // rosidl maps the .msg `char` to uint8.
        "uint8" | "char" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "bool" => 15,
        "byte" => 16,
        "string" => 17,
        "wstring" => 18,
        _ => panic!("no type id for {p}"),
    }
}

/// The node's dispatch from a type name to its Rust type: `with_known_type!` for the types that
/// travel on topics (`play`, `echo`, `record`: messages, and an action's feedback message, which
/// has a topic of its own), `with_any_type!` for every part under msg/ too (the request and
/// response of each service, whose topics announce their hashes).
fn dispatch(msgs: &BTreeMap<(String, String), Msg>) -> String {
    let on_topics = |m: &&Msg| m.kind == "msg" || m.name.ends_with("_FeedbackMessage");
    let mut out = String::from("// Generated by build.rs from msg/; do not edit.\n");
    out.push_str(&dispatch_macro(
        "with_known_type",
        "message type",
        msgs.values().filter(on_topics),
    ));
    out.push_str(&dispatch_macro("with_any_type", "type", msgs.values()));
    out
}

/// A macro that runs `$body` with `$T` the Rust type of the ROS 2 type named `$name`.
fn dispatch_macro<'a>(macro_name: &str, what: &str, msgs: impl Iterator<Item = &'a Msg>) -> String {
    let mut known = format!(
        "/// Runs `$body` with `$T` the {what} named `$name` (`pkg/msg/Type`), for those under\n\
         /// msg/, or gives `$otherwise`.\n\
         #[allow(unused_macros)]\n\
         macro_rules! {macro_name} {{\n    \
         ($name:expr, $T:ident => $body:expr, $otherwise:expr) => {{{{\n        \
         match $name {{\n",
    );
    for m in msgs {
        writeln!(
            known,
            "            \"{p}/{k}/{n}\" => {{\n                type $T = crate::wire::msgs::{p}::{k}::{r};\n                $body\n            }}",
            p = m.package,
            k = m.kind,
            n = m.name,
            r = m.name.replace('_', "")
        )
        .unwrap();
    }
    known.push_str("            _ => $otherwise,\n        }\n    }};\n}\n");
    known
}
