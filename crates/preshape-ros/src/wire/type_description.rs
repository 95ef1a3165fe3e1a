//! REP 2011's `~/get_type_description` (type_description_interfaces/srv/GetTypeDescription):
//! the description of each type the node has an endpoint of, found by its hash as rcl finds it,
//! from the hashable description `build.rs` writes and, when asked, each type's `.msg` text.

use crate::wire::msgs::type_description_interfaces::msg::{
    Field, FieldType, IndividualTypeDescription, TypeDescription, TypeSource,
};
use crate::wire::msgs::type_description_interfaces::srv::{
    GetTypeDescriptionRequest, GetTypeDescriptionResponse,
};
use crate::wire::msgs::{definition_of, description_of};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::sync::Mutex;

/// The types the node's endpoints carry, by hash.
static IN_USE: Mutex<BTreeMap<String, String>> = Mutex::new(BTreeMap::new());

/// Records that an endpoint of `ty` (`pkg/msg/Type`), whose hash is `hash`, was made.
pub(crate) fn record_in_use(hash: &str, ty: &str) {
    let mut m = IN_USE.lock().unwrap_or_else(|e| e.into_inner());
    m.insert(hash.to_string(), ty.to_string());
}

fn in_use(hash: &str) -> Option<String> {
    let m = IN_USE.lock().unwrap_or_else(|e| e.into_inner());
    m.get(hash).cloned()
}

/// The answer to a request: by the request's hash; a `type_name` that is not that hash's type
/// is refused with the reason.
pub fn describe(req: &GetTypeDescriptionRequest) -> GetTypeDescriptionResponse {
    let refused = |why: String| GetTypeDescriptionResponse {
        successful: false,
        failure_reason: why,
        ..Default::default()
    };
    let Some(ty) = in_use(&req.type_hash) else {
        return refused(format!(
            "type hash '{}' not currently in use by this node",
            req.type_hash
        ));
    };
    if !req.type_name.is_empty() && req.type_name != ty {
        return refused(format!(
            "{} is the hash of {ty}, not of {}",
            req.type_hash, req.type_name
        ));
    }
    let Some(description) = description_of(&ty).and_then(parse) else {
        return refused(format!("no description of {ty}"));
    };
    GetTypeDescriptionResponse {
        successful: true,
        failure_reason: String::new(),
        type_sources: match req.include_type_sources {
            true => definition_of(&ty)
                .map(|d| sources(&ty, d))
                .unwrap_or_default(),
            false => Vec::new(),
        },
        type_description: description,
        extra_information: Vec::new(),
    }
}

#[derive(Deserialize)]
struct Json {
    type_description: JsonType,
    referenced_type_descriptions: Vec<JsonType>,
}

#[derive(Deserialize)]
struct JsonType {
    type_name: String,
    fields: Vec<JsonField>,
}

#[derive(Deserialize)]
struct JsonField {
    name: String,
    #[serde(rename = "type")]
    ty: JsonFieldType,
}

#[derive(Deserialize)]
struct JsonFieldType {
    type_id: u8,
    capacity: u64,
    string_capacity: u64,
    nested_type_name: String,
}

/// The hashable description (JSON) as the service's message. It has no default values: the
/// hash leaves them out, and so does this answer.
fn parse(json: &str) -> Option<TypeDescription> {
    let j: Json = serde_json::from_str(json).ok()?;
    let individual = |t: JsonType| IndividualTypeDescription {
        type_name: t.type_name,
        fields: t
            .fields
            .into_iter()
            .map(|f| Field {
                name: f.name,
                r#type: FieldType {
                    type_id: f.ty.type_id,
                    capacity: f.ty.capacity,
                    string_capacity: f.ty.string_capacity,
                    nested_type_name: f.ty.nested_type_name,
                },
                default_value: String::new(),
            })
            .collect(),
    };
    Some(TypeDescription {
        type_description: individual(j.type_description),
        referenced_type_descriptions: j
            .referenced_type_descriptions
            .into_iter()
            .map(individual)
            .collect(),
    })
}

/// Each type's `.msg` text, from the `ros2msg` schema: the type's own, then each dependency's
/// after its `MSG: pkg/Type` line.
fn sources(ty: &str, definition: &str) -> Vec<TypeSource> {
    let separator = format!("\n{}\n", "=".repeat(80));
    let mut out = Vec::new();
    for (i, part) in definition.split(separator.as_str()).enumerate() {
        let (name, text) = match (i, part.strip_prefix("MSG: ")) {
            (0, _) | (_, None) => (ty.to_string(), part),
            (_, Some(rest)) => {
                let (name, text) = rest.split_once('\n').unwrap_or((rest, ""));
                let full = match name.split_once('/') {
                    Some((pkg, t)) => format!("{pkg}/msg/{t}"),
                    None => name.to_string(),
                };
                (full, text)
            }
        };
        out.push(TypeSource {
            type_name: name,
            encoding: "msg".into(),
            raw_file_contents: text.trim_end().to_string() + "\n",
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::msgs::type_hash_of;

    #[test]
    fn a_type_in_use_is_described_by_its_hash_with_its_sources() {
        let ty = "geometry_msgs/msg/Vector3";
        let hash = type_hash_of(ty).unwrap();
        let ask = |type_hash: &str, type_name: &str| {
            describe(&GetTypeDescriptionRequest {
                type_name: type_name.into(),
                type_hash: type_hash.into(),
                include_type_sources: true,
            })
        };
        assert!(!ask(&hash, ty).successful, "not in use yet");
        record_in_use(&hash, ty);
        let a = ask(&hash, ty);
        assert!(a.successful, "{}", a.failure_reason);
        let names: Vec<_> = a
            .type_description
            .type_description
            .fields
            .iter()
            .map(|f| f.name.as_str())
            .collect();
        assert_eq!(names, ["x", "y", "z"]);
        // float64: FieldType.FIELD_TYPE_DOUBLE.
        assert!(a
            .type_description
            .type_description
            .fields
            .iter()
            .all(|f| f.r#type.type_id == 11));
        assert_eq!(a.type_sources.len(), 1);
        assert_eq!(a.type_sources[0].type_name, ty);
        assert!(a.type_sources[0].raw_file_contents.contains("float64 z"));
        assert!(!ask(&hash, "geometry_msgs/msg/Point").successful);
        assert!(!ask("RIHS01_00", "").successful);
    }
}
