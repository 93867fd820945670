//! Field paths into a scenario: `vehicle.mass`, `controller.kp[0]`, `forces[1].magnitude`.
//!
//! A path is a dotted list of keys, each optionally followed by array indices. It addresses a
//! value in the scenario file *as parsed with its defaults filled in* (the [`ScenarioFile`]
//! serialized back to a table), so fields left at their defaults can be swept too. A key that
//! is missing from its table is inserted; the scenario's strict parser then rejects it if the
//! schema has no such field, and that error becomes the path's error.
//!
//! [`ScenarioFile`]: hitch_scenario::ScenarioFile

use std::fmt;
use toml::Value;

/// One step of a path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Segment {
    /// A table key.
    Key(String),
    /// An array index.
    Index(usize),
}

/// A parsed field path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldPath {
    text: String,
    segments: Vec<Segment>,
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

/// Why a path could not be used.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PathError(pub String);

impl fmt::Display for PathError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

fn valid_key(k: &str) -> bool {
    !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

impl FieldPath {
    /// Parse `a.b[0].c`. Keys are TOML bare keys (letters, digits, `_`, `-`).
    pub fn parse(text: &str) -> Result<Self, PathError> {
        let bad = |why: &str| {
            PathError(format!(
                "{text:?} is not a field path ({why}); e.g. \"vehicle.mass\", \"controller.kp[0]\""
            ))
        };
        let mut segments = Vec::new();
        for part in text.split('.') {
            let (key, mut rest) = match part.find('[') {
                Some(i) => (&part[..i], &part[i..]),
                None => (part, ""),
            };
            if !valid_key(key) {
                return Err(bad(if key.is_empty() {
                    "an empty key"
                } else {
                    "a key with characters other than letters, digits, _ and -"
                }));
            }
            segments.push(Segment::Key(key.to_string()));
            while !rest.is_empty() {
                let close = rest.find(']').ok_or_else(|| bad("an unclosed ["))?;
                let idx: usize =
                    rest[1..close].parse().map_err(|_| bad("an index that is not a whole number"))?;
                segments.push(Segment::Index(idx));
                rest = &rest[close + 1..];
                if !rest.is_empty() && !rest.starts_with('[') {
                    return Err(bad("text after ]"));
                }
            }
        }
        Ok(Self { text: text.to_string(), segments })
    }

    /// The path as written.
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// The segments.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The text of the first `n` segments (for messages).
    fn prefix(&self, n: usize) -> String {
        let mut s = String::new();
        for seg in &self.segments[..n] {
            match seg {
                Segment::Key(k) if s.is_empty() => s.push_str(k),
                Segment::Key(k) => {
                    s.push('.');
                    s.push_str(k);
                }
                Segment::Index(i) => s.push_str(&format!("[{i}]")),
            }
        }
        s
    }

    /// The value at this path in `root`, if present.
    pub fn get<'a>(&self, root: &'a Value) -> Option<&'a Value> {
        let mut v = root;
        for seg in &self.segments {
            v = match (seg, v) {
                (Segment::Key(k), Value::Table(t)) => t.get(k)?,
                (Segment::Index(i), Value::Array(a)) => a.get(*i)?,
                _ => return None,
            };
        }
        Some(v)
    }

    /// Set the value at this path in `root` to `value`. A missing key is inserted (a missing
    /// intermediate key as an empty table); an index past an array's end, or a step through a
    /// value that is not a table or an array, is an error.
    pub fn set(&self, root: &mut Value, value: Value) -> Result<(), PathError> {
        let n = self.segments.len();
        let mut v = root;
        for (j, seg) in self.segments.iter().enumerate() {
            let last = j + 1 == n;
            v = match seg {
                Segment::Key(k) => {
                    let Value::Table(t) = v else {
                        return Err(PathError(format!(
                            "`{}`: `{}` is not a table",
                            self.text,
                            self.prefix(j)
                        )));
                    };
                    if !t.contains_key(k) {
                        let fresh = match self.segments.get(j + 1) {
                            Some(Segment::Index(_)) => {
                                return Err(PathError(format!(
                                    "`{}`: `{}` is not in the scenario; set it in the scenario file to address its elements",
                                    self.text,
                                    self.prefix(j + 1)
                                )));
                            }
                            Some(Segment::Key(_)) => Value::Table(Default::default()),
                            None => value.clone(),
                        };
                        t.insert(k.clone(), fresh);
                    }
                    t.get_mut(k).expect("inserted")
                }
                Segment::Index(i) => {
                    let Value::Array(a) = v else {
                        return Err(PathError(format!(
                            "`{}`: `{}` is not an array",
                            self.text,
                            self.prefix(j)
                        )));
                    };
                    let len = a.len();
                    a.get_mut(*i).ok_or_else(|| {
                        PathError(format!(
                            "`{}`: index {i} is past the end of `{}` ({len} elements)",
                            self.text,
                            self.prefix(j)
                        ))
                    })?
                }
            };
            if last {
                *v = value;
                return Ok(());
            }
        }
        Ok(())
    }
}

/// A number as the TOML value a field of type `like` takes: an integer where the field holds
/// an integer and the number is whole, a float otherwise.
pub fn number_like(like: Option<&Value>, x: f64) -> Value {
    match like {
        Some(Value::Integer(_)) if x.fract() == 0.0 && x.abs() < 9.0e15 => Value::Integer(x as i64),
        _ => Value::Float(x),
    }
}

/// The number a TOML value holds, if it is one.
pub fn as_number(v: &Value) -> Option<f64> {
    match v {
        Value::Float(x) => Some(*x),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> Value {
        Value::Table(toml::from_str(text).unwrap())
    }

    #[test]
    fn parses_keys_and_indices() {
        let p = FieldPath::parse("forces[1].magnitude").unwrap();
        assert_eq!(
            p.segments(),
            &[Segment::Key("forces".into()), Segment::Index(1), Segment::Key("magnitude".into())]
        );
        assert_eq!(FieldPath::parse("a.b[0][2]").unwrap().segments().len(), 4);
        for bad in ["", "a..b", "a.b[", "a[x]", "a[0]b", "a b", ".a"] {
            assert!(FieldPath::parse(bad).is_err(), "{bad:?} accepted");
        }
    }

    #[test]
    fn gets_and_sets_nested_values() {
        let mut v = table("x = 1\n[vehicle]\nmass = 1.0\n[wind]\nvelocity = [1.0, 2.0, 3.0]\n");
        let p = FieldPath::parse("wind.velocity[1]").unwrap();
        assert_eq!(p.get(&v), Some(&Value::Float(2.0)));
        p.set(&mut v, Value::Float(5.0)).unwrap();
        assert_eq!(p.get(&v), Some(&Value::Float(5.0)));
        // A missing leaf and a missing table are inserted.
        FieldPath::parse("vehicle.arm").unwrap().set(&mut v, Value::Float(0.2)).unwrap();
        FieldPath::parse("rates.physics_dt").unwrap().set(&mut v, Value::Float(0.002)).unwrap();
        assert_eq!(FieldPath::parse("rates.physics_dt").unwrap().get(&v), Some(&Value::Float(0.002)));
        // An index past the end, through a number, or into a missing array: errors naming the part.
        let e = FieldPath::parse("wind.velocity[3]").unwrap().set(&mut v, Value::Float(0.0)).unwrap_err();
        assert!(e.0.contains("index 3 is past the end of `wind.velocity` (3 elements)"), "{e}");
        let e = FieldPath::parse("x.y").unwrap().set(&mut v, Value::Float(0.0)).unwrap_err();
        assert!(e.0.contains("`x` is not a table"), "{e}");
        let e = FieldPath::parse("gusts.sigma[0]").unwrap().set(&mut v, Value::Float(0.0)).unwrap_err();
        assert!(e.0.contains("`gusts.sigma` is not in the scenario"), "{e}");
    }

    #[test]
    fn numbers_keep_the_field_type() {
        assert_eq!(number_like(Some(&Value::Integer(3)), 4.0), Value::Integer(4));
        assert_eq!(number_like(Some(&Value::Integer(3)), 4.5), Value::Float(4.5));
        assert_eq!(number_like(Some(&Value::Float(3.0)), 4.0), Value::Float(4.0));
        assert_eq!(number_like(None, 4.0), Value::Float(4.0));
    }
}
