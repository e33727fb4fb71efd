//! JSON for floats that may be ±∞ or NaN (a level-0 threshold is +∞, a margin −∞): finite
//! values as numbers, the others as the strings `"inf"`, `"-inf"` and `"NaN"`, which
//! `serde_json` would otherwise write as `null` and then fail to read back.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// One float (use as `#[serde(with = "crate::rare::json::float")]`).
pub mod float {
    use super::*;

    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        JsonF64(*x).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        JsonF64::deserialize(d).map(|v| v.0)
    }
}

/// An array of floats.
pub mod floats {
    use super::*;

    pub fn serialize<S: Serializer, const N: usize>(x: &[f64; N], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(x.iter().map(|v| JsonF64(*v)))
    }

    pub fn deserialize<'de, D: Deserializer<'de>, const N: usize>(
        d: D,
    ) -> Result<[f64; N], D::Error> {
        let v: Vec<JsonF64> = Vec::deserialize(d)?;
        let n = v.len();
        <[JsonF64; N]>::try_from(v)
            .map(|a| a.map(|x| x.0))
            .map_err(|_| serde::de::Error::custom(format!("{n} values; expected {N}")))
    }
}

/// A float that may be non-finite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JsonF64(pub f64);

impl Serialize for JsonF64 {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let x = self.0;
        if x.is_finite() {
            s.serialize_f64(x)
        } else if x.is_nan() {
            s.serialize_str("NaN")
        } else if x > 0.0 {
            s.serialize_str("inf")
        } else {
            s.serialize_str("-inf")
        }
    }
}

impl<'de> Deserialize<'de> for JsonF64 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Number(f64),
            Text(String),
        }
        match Raw::deserialize(d)? {
            Raw::Number(x) => Ok(JsonF64(x)),
            Raw::Text(t) => match t.as_str() {
                "inf" => Ok(JsonF64(f64::INFINITY)),
                "-inf" => Ok(JsonF64(f64::NEG_INFINITY)),
                "NaN" => Ok(JsonF64(f64::NAN)),
                _ => Err(serde::de::Error::custom(format!(
                    "\"{t}\" is not a number (finite, \"inf\", \"-inf\" or \"NaN\")"
                ))),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_values_round_trip() {
        for x in [
            0.0,
            -1.5e-300,
            3.25,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ] {
            let text = serde_json::to_string(&JsonF64(x)).unwrap();
            let back: JsonF64 = serde_json::from_str(&text).unwrap();
            assert!(
                back.0 == x || (x.is_nan() && back.0.is_nan()),
                "{x} → {text}"
            );
        }
        assert!(serde_json::from_str::<JsonF64>("\"infinity\"").is_err());
    }
}
