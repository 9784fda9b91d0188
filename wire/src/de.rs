//! Deserialisation helpers the bodies share.

use std::{fmt, marker::PhantomData};

use serde::de::{self, Deserializer, MapAccess, Visitor};

/// Deserialize `T` from a JSON object only: a struct is read from a map here, never a sequence.
/// Used for request bodies and, by `#[serde(deserialize_with = "object")]`, for nested structs.
pub fn object<'de, D, T>(deserializer: D) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
    T: de::Deserialize<'de>,
{
    deserializer.deserialize_map(ObjectVisitor(PhantomData))
}

struct ObjectVisitor<T>(PhantomData<T>);

impl<'de, T: de::Deserialize<'de>> Visitor<'de> for ObjectVisitor<T> {
    type Value = T;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a JSON object")
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
        T::deserialize(de::value::MapAccessDeserializer::new(map))
    }
}
