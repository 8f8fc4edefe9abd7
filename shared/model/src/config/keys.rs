//! Each configuration key declared once — its table and name, type, default, the values it
//! takes and its documentation — by [`config_table!`], which makes the table's struct, its
//! `Default`, and the key list the range check and `docs/config.md` are read from. A key's
//! unit is in its name (`_s`, `_n`, `_m_per_n` …): [`unit_of`] reads it.

use serde::Serialize;

/// The values a key takes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Bounds {
    /// A number from `lo` to `hi`, both included.
    Range { lo: f64, hi: f64 },
    /// What its type allows (a switch, a name): the type checks it.
    Any,
}

/// A number from `lo` to `hi`.
pub const fn range(lo: f64, hi: f64) -> Bounds {
    Bounds::Range { lo, hi }
}

/// One key of a configuration table, with its value in one configuration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Key {
    /// The TOML table (`controller`, `timing` …).
    pub table: &'static str,
    pub name: &'static str,
    /// Its value, as TOML writes it.
    pub value: String,
    /// Its value as a number, for a key with a range.
    pub number: Option<f64>,
    pub bounds: Bounds,
    /// The unit its name carries ("" for none).
    pub unit: &'static str,
    /// Its documentation, one paragraph.
    pub doc: String,
}

impl Key {
    /// `table.name`, as errors and the docs name it.
    pub fn path(&self) -> String {
        format!("{}.{}", self.table, self.name)
    }
}

/// A key's value as the range check and the docs read it.
pub trait KeyValue {
    /// The value as a number, for a key with a range.
    fn number(&self) -> Option<f64>;
    /// The value as TOML writes it.
    fn text(&self) -> String;
}

impl KeyValue for f64 {
    fn number(&self) -> Option<f64> {
        Some(*self)
    }
    fn text(&self) -> String {
        toml::Value::Float(*self).to_string()
    }
}

impl KeyValue for u32 {
    fn number(&self) -> Option<f64> {
        Some(f64::from(*self))
    }
    fn text(&self) -> String {
        self.to_string()
    }
}

impl KeyValue for bool {
    fn number(&self) -> Option<f64> {
        None
    }
    fn text(&self) -> String {
        self.to_string()
    }
}

/// A name (an enum with serde's lower-case names).
macro_rules! named_key_value {
    ($($t:ty),*) => {$(
        impl $crate::config::keys::KeyValue for $t {
            fn number(&self) -> Option<f64> {
                None
            }
            fn text(&self) -> String {
                toml::Value::try_from(self).map(|v| v.to_string()).unwrap_or_default()
            }
        }
    )*};
}
pub(crate) use named_key_value;

/// The unit a key's name ends with ("" for a dimensionless key).
pub fn unit_of(name: &str) -> &'static str {
    // Longest suffixes first: `_n_per_s` before `_s`.
    const UNITS: [(&str, &str); 14] = [
        ("_nm_per_rad", "N·m/rad"),
        ("_m_per_rad", "m/rad"),
        ("_m_per_n", "m/N"),
        ("_n_per_s", "N/s"),
        ("_per_s", "1/s"),
        ("_rad_s", "rad/s"),
        ("_m_s", "m/s"),
        ("_n_s", "N·s"),
        ("_rad", "rad"),
        ("_hz", "Hz"),
        ("_s", "s"),
        ("_n", "N"),
        ("_m", "m"),
        ("_cycles", "cycles"),
    ];
    UNITS.iter().find(|(suffix, _)| name.ends_with(suffix)).map_or("", |(_, unit)| unit)
}

/// Joins a key's doc lines (`///` comments) into one paragraph.
pub fn paragraph(lines: &[&str]) -> String {
    lines.iter().map(|l| l.trim()).filter(|l| !l.is_empty()).collect::<Vec<_>>().join(" ")
}

/// A configuration table, each key declared once:
/// `/// doc` lines, then `name: Type = default, bounds;`.
macro_rules! config_table {
    (
        $(#[doc = $table_doc:literal])*
        pub struct $name:ident in $table:literal {
            $(
                $(#[doc = $doc:literal])*
                $field:ident : $ty:ty = $default:expr, $bounds:expr;
            )*
        }
    ) => {
        $(#[doc = $table_doc])*
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(deny_unknown_fields, default)]
        pub struct $name {
            $(
                $(#[doc = $doc])*
                pub $field: $ty,
            )*
        }

        impl Default for $name {
            fn default() -> Self {
                Self { $($field: $default,)* }
            }
        }

        impl $name {
            /// Every key of this table, as declared, with its value here.
            pub fn keys(&self) -> Vec<$crate::config::keys::Key> {
                use $crate::config::keys::{Key, KeyValue, paragraph, unit_of};
                vec![$(
                    Key {
                        table: $table,
                        name: stringify!($field),
                        value: KeyValue::text(&self.$field),
                        number: KeyValue::number(&self.$field),
                        bounds: $bounds,
                        unit: unit_of(stringify!($field)),
                        doc: paragraph(&[$($doc),*]),
                    },
                )*]
            }
        }
    };
}
pub(crate) use config_table;
