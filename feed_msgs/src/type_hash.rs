//! RIHS01 type hashes (REP 2011): sha256 of the type description JSON, in the exact layout of
//! `rosidl_generator_type_description` (default values removed, referenced types sorted).

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::sync::{Mutex, OnceLock};

use sha2::{Digest, Sha256};
use thiserror::Error;

use crate::spec::{ArrayKind, BaseType, MsgSpec, Primitive, SpecError};
use crate::type_name::split_type_name;

#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum TypeHashError {
    #[error(transparent)]
    Spec(#[from] SpecError),
    #[error("{0} has no fields (rosidl would add a placeholder member; not supported here)")]
    Empty(String),
}

// type_description_interfaces/msg/FieldType
fn primitive_id(p: Primitive) -> (u8, u64) {
    use Primitive::*;
    match p {
        Int8 => (2, 0),
        UInt8 | Char => (3, 0), // .msg `char` is an alias of uint8
        Int16 => (4, 0),
        UInt16 => (5, 0),
        Int32 => (6, 0),
        UInt32 => (7, 0),
        Int64 => (8, 0),
        UInt64 => (9, 0),
        Float32 => (10, 0),
        Float64 => (11, 0),
        Bool => (15, 0),
        Byte => (16, 0),
        String { bound: None } => (17, 0),
        WString { bound: None } => (18, 0),
        String { bound: Some(n) } => (21, n),
        WString { bound: Some(n) } => (22, n),
    }
}

fn describe(spec: &MsgSpec, out: &mut String) -> Result<(), TypeHashError> {
    let full = format!("{}/{}/{}", spec.package, spec.kind, spec.name);
    if spec.fields.is_empty() {
        return Err(TypeHashError::Empty(full));
    }
    write!(out, "{{\"type_name\": \"{full}\", \"fields\": [").unwrap();
    for (i, f) in spec.fields.iter().enumerate() {
        let (mut id, string_capacity, nested) = match &f.ty.base {
            BaseType::Primitive(p) => {
                let (id, sc) = primitive_id(*p);
                (id as u32, sc, String::new())
            }
            BaseType::Nested { package, name } => (1, 0, format!("{package}/msg/{name}")),
        };
        let capacity = match f.ty.array {
            ArrayKind::Single => 0,
            ArrayKind::Fixed(n) => {
                id += 48;
                n
            }
            ArrayKind::Bounded(n) => {
                id += 96;
                n
            }
            ArrayKind::Unbounded => {
                id += 144;
                0
            }
        };
        if i > 0 {
            out.push_str(", ");
        }
        write!(
            out,
            "{{\"name\": \"{}\", \"type\": {{\"type_id\": {id}, \"capacity\": {capacity}, \"string_capacity\": {string_capacity}, \"nested_type_name\": \"{nested}\"}}}}",
            f.name
        )
        .unwrap();
    }
    out.push_str("]}");
    Ok(())
}

/// The RIHS01 hash of `type_name` with .msg text `definition`; dependencies' texts come from
/// `lookup` (given `pkg/Type`).
pub fn type_hash_of(
    type_name: &str,
    definition: &str,
    lookup: impl Fn(&str) -> Option<&'static str>,
) -> Result<String, TypeHashError> {
    let top = MsgSpec::parse(type_name, definition)?;
    // every referenced type, transitively, sorted by full name
    let mut refs: BTreeMap<String, MsgSpec> = BTreeMap::new();
    let mut todo: Vec<String> = top.dependencies().into_iter().collect();
    while let Some(dep) = todo.pop() {
        let t = split_type_name(&dep).map_err(SpecError::from)?;
        let full = t.full();
        if refs.contains_key(&full) {
            continue;
        }
        let text = lookup(&dep).ok_or_else(|| SpecError::UnknownDependency {
            type_name: type_name.to_string(),
            dependency: dep.clone(),
        })?;
        let spec = MsgSpec::parse(&dep, text)?;
        todo.extend(spec.dependencies());
        refs.insert(full, spec);
    }
    let mut json = String::from("{\"type_description\": ");
    describe(&top, &mut json)?;
    json.push_str(", \"referenced_type_descriptions\": [");
    for (i, spec) in refs.values().enumerate() {
        if i > 0 {
            json.push_str(", ");
        }
        describe(spec, &mut json)?;
    }
    json.push_str("]}");
    let digest = Sha256::digest(json.as_bytes());
    let mut hash = String::from("RIHS01_");
    for b in digest {
        write!(hash, "{b:02x}").unwrap();
    }
    Ok(hash)
}

/// [`type_hash_of`], computed once per type name for the process's lifetime.
pub(crate) fn cached_type_hash(
    type_name: &'static str,
    definition: &'static str,
    lookup: fn(&str) -> Option<&'static str>,
) -> Result<&'static str, TypeHashError> {
    static CACHE: OnceLock<Mutex<HashMap<&'static str, &'static str>>> = OnceLock::new();
    let cache = CACHE.get_or_init(Default::default);
    if let Some(h) = cache.lock().unwrap_or_else(|p| p.into_inner()).get(type_name) {
        return Ok(h);
    }
    let hash: &'static str = Box::leak(type_hash_of(type_name, definition, lookup)?.into_boxed_str());
    cache.lock().unwrap_or_else(|p| p.into_inner()).insert(type_name, hash);
    Ok(hash)
}
