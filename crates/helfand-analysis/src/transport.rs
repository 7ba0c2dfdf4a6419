//! The transport coefficients as data. Each [`Transport`] knows where its mean-square increment
//! comes from (which Helfand components, or D's positions), its prefactor, its Enskog value, its
//! JSON key, table label and per-component names; the report, [`combine`](crate::combine), the
//! table and the curves CSV iterate over [`Transport::ALL`] instead of naming coefficients.
//!
//! Adding a coefficient built from existing Helfand components: a variant here, in
//! [`Transport::ALL`] and in [`Transport::descriptor`] (one arm). A coefficient that needs new
//! components also adds them, with their kinetic rates and collisional jumps, to
//! `helfand_engine::moments` (`layout.rs` aliases their indices).

use crate::layout::{C_BULK, C_HEAT_X, C_HEAT_Y, C_SHEAR_DIAG, C_SHEAR_XY, D_X, D_Y};
use helfand_engine::theory::Enskog;
use serde::de::{self, Deserializer, IgnoredAny, MapAccess, Visitor};
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};
use std::fmt;

/// A transport coefficient of the analysis. Serialized as its [`key`](Transport::key).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Transport {
    /// Self-diffusion D, from the per-disk MSD of the unfolded positions.
    Diffusion,
    /// Shear viscosity η, from the shear xy and (xx−yy)/2 Helfand moments.
    ShearViscosity,
    /// Bulk viscosity ζ, from the trace/2 Helfand moment (mean increment removed).
    BulkViscosity,
    /// Heat conductivity λ, from the heat x and y Helfand moments.
    HeatConductivity,
}

/// Where a coefficient's mean-square increment comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Source {
    /// The per-disk MSD of the unfolded positions, summed over these axes of D's sums
    /// (`layout::D_X`, `layout::D_Y`); fitted over D's own window.
    Positions { axes: &'static [usize] },
    /// These Helfand components (`layout::C_*`), their mean-square increments averaged (never
    /// the moments themselves); with `subtract_mean`, ⟨ΔG²⟩ − ⟨ΔG⟩² per lag (the bulk moment
    /// grows like p V t).
    Helfand {
        components: &'static [usize],
        subtract_mean: bool,
    },
}

/// The factor turning a slope of the mean-square increment into the coefficient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Prefactor {
    /// 1/(2d), d = 2: D from the per-disk MSD.
    PerDimension,
    /// 1/(2 V k_BT): η and ζ (the moments carry the mass, m = 1).
    Volume,
    /// 1/(2 V k_BT²): λ.
    VolumeTemperature,
}

/// Everything the analysis needs to know about one coefficient.
#[derive(Debug)]
pub(crate) struct Descriptor {
    /// JSON key, curve name, error label: `shear_viscosity`.
    pub key: &'static str,
    /// Row label of the table (ASCII): `eta`.
    pub label: &'static str,
    pub source: Source,
    pub prefactor: Prefactor,
    /// Names of the per-component values in [`Components`], one per component (or axis) of the
    /// source; empty when the coefficient has a single component.
    pub component_keys: &'static [&'static str],
    /// The Enskog value at k_BT = 1.
    pub enskog: fn(&Enskog) -> f64,
}

impl Transport {
    /// Every coefficient, in the order of the JSON, the table and the curves.
    pub const ALL: [Transport; 4] = [
        Transport::Diffusion,
        Transport::ShearViscosity,
        Transport::BulkViscosity,
        Transport::HeatConductivity,
    ];
    /// How many coefficients there are.
    pub const COUNT: usize = Transport::ALL.len();

    pub(crate) fn descriptor(self) -> &'static Descriptor {
        match self {
            Transport::Diffusion => &Descriptor {
                key: "diffusion",
                label: "D",
                source: Source::Positions { axes: &[D_X, D_Y] },
                prefactor: Prefactor::PerDimension,
                component_keys: &["diffusion_x", "diffusion_y"],
                enskog: |e| e.diffusion,
            },
            Transport::ShearViscosity => &Descriptor {
                key: "shear_viscosity",
                label: "eta",
                source: Source::Helfand {
                    components: &[C_SHEAR_XY, C_SHEAR_DIAG],
                    subtract_mean: false,
                },
                prefactor: Prefactor::Volume,
                component_keys: &["shear_xy", "shear_diagonal"],
                enskog: |e| e.shear_viscosity,
            },
            Transport::BulkViscosity => &Descriptor {
                key: "bulk_viscosity",
                label: "zeta",
                source: Source::Helfand {
                    components: &[C_BULK],
                    subtract_mean: true,
                },
                prefactor: Prefactor::Volume,
                component_keys: &[],
                enskog: |e| e.bulk_viscosity,
            },
            Transport::HeatConductivity => &Descriptor {
                key: "heat_conductivity",
                label: "lambda",
                source: Source::Helfand {
                    components: &[C_HEAT_X, C_HEAT_Y],
                    subtract_mean: false,
                },
                prefactor: Prefactor::VolumeTemperature,
                component_keys: &["heat_x", "heat_y"],
                enskog: |e| e.heat_conductivity,
            },
        }
    }

    /// The JSON key and curve name, e.g. `shear_viscosity`.
    pub fn key(self) -> &'static str {
        self.descriptor().key
    }

    /// The short ASCII label of the table, e.g. `eta`.
    pub fn label(self) -> &'static str {
        self.descriptor().label
    }

    /// The coefficient whose [`key`](Transport::key) this is.
    pub fn from_key(key: &str) -> Option<Transport> {
        Transport::ALL.into_iter().find(|t| t.key() == key)
    }

    /// Whether it comes from the Helfand moments (computed on every Δt grid, in both kinetic
    /// modes, and split into kinetic, collisional and cross parts), rather than from D's
    /// positions.
    pub fn from_helfand_moments(self) -> bool {
        matches!(self.descriptor().source, Source::Helfand { .. })
    }

    /// Its Enskog value from `enskog` (computed at k_BT = 1; transport coefficients scale with
    /// √(k_BT)).
    pub fn enskog(self, enskog: &Enskog) -> f64 {
        (self.descriptor().enskog)(enskog)
    }

    /// The factor turning a slope of its mean-square increment (per unit time) into the
    /// coefficient, in a box of area `volume` at `temperature` k_BT.
    pub fn prefactor(self, volume: f64, temperature: f64) -> f64 {
        match self.descriptor().prefactor {
            Prefactor::PerDimension => 0.25,
            Prefactor::Volume => 1.0 / (2.0 * volume * temperature),
            Prefactor::VolumeTemperature => 1.0 / (2.0 * volume * temperature * temperature),
        }
    }
}

impl fmt::Display for Transport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.key())
    }
}

impl Serialize for Transport {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.key())
    }
}

impl<'de> Deserialize<'de> for Transport {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let key = String::deserialize(deserializer)?;
        Transport::from_key(&key).ok_or_else(|| {
            de::Error::custom(format!(
                "unknown coefficient '{key}' (expected one of {})",
                Transport::ALL.map(Transport::key).join(", ")
            ))
        })
    }
}

/// One value per transport coefficient, some possibly absent, iterated and serialized in the
/// order of [`Transport::ALL`] as a JSON object keyed by [`Transport::key`]. An
/// [`Analysis`](crate::Analysis) holds every coefficient; a [`ScanEntry`](crate::ScanEntry)
/// those [from the Helfand moments](Transport::from_helfand_moments). Like a map, indexing with
/// an absent coefficient panics; [`get`](ByTransport::get) does not.
#[derive(Debug, Clone, PartialEq)]
pub struct ByTransport<T> {
    slots: [Option<T>; Transport::COUNT],
}

impl<T> ByTransport<T> {
    /// An empty map: no coefficient present.
    pub fn new() -> Self {
        ByTransport {
            slots: std::array::from_fn(|_| None),
        }
    }

    /// Sets the value of `transport`, returning the previous one.
    pub fn insert(&mut self, transport: Transport, value: T) -> Option<T> {
        self.slots[transport as usize].replace(value)
    }

    /// The value of `transport`, if present.
    pub fn get(&self, transport: Transport) -> Option<&T> {
        self.slots[transport as usize].as_ref()
    }

    /// The coefficients present, in the order of [`Transport::ALL`].
    pub fn iter(&self) -> impl Iterator<Item = (Transport, &T)> {
        Transport::ALL
            .into_iter()
            .filter_map(|t| self.get(t).map(|v| (t, v)))
    }
}

impl<T> Default for ByTransport<T> {
    fn default() -> Self {
        ByTransport::new()
    }
}

impl<T> FromIterator<(Transport, T)> for ByTransport<T> {
    fn from_iter<I: IntoIterator<Item = (Transport, T)>>(iter: I) -> Self {
        let mut out = ByTransport::new();
        for (t, v) in iter {
            out.insert(t, v);
        }
        out
    }
}

impl<T> std::ops::Index<Transport> for ByTransport<T> {
    type Output = T;
    fn index(&self, transport: Transport) -> &T {
        self.get(transport)
            .unwrap_or_else(|| panic!("no {transport} in this result"))
    }
}

impl<T: Serialize> Serialize for ByTransport<T> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.iter().count()))?;
        for (t, v) in self.iter() {
            map.serialize_entry(t.key(), v)?;
        }
        map.end()
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for ByTransport<T> {
    /// Keys that name no coefficient are ignored: the map is flattened into objects that carry
    /// other fields too.
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Entries<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for Entries<T> {
            type Value = ByTransport<T>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an object keyed by transport coefficient")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut out = ByTransport::new();
                while let Some(key) = map.next_key::<String>()? {
                    match Transport::from_key(&key) {
                        Some(t) => {
                            out.insert(t, map.next_value()?);
                        }
                        None => {
                            map.next_value::<IgnoredAny>()?;
                        }
                    }
                }
                Ok(out)
            }
        }
        deserializer.deserialize_map(Entries(std::marker::PhantomData))
    }
}

/// Per-component values: the slope fit of each component's own mean-square increment (shear xy
/// and (xx−yy)/2, heat x and y, D along x and y), for the coefficients with more than one
/// component; keyed by name (`shear_xy`, …, see [`Transport`]), in the order of
/// [`Transport::ALL`]. Two are equal when they hold the same values by name, in any order (a
/// `serde_json::Value` sorts its keys).
#[derive(Debug, Clone, Default)]
pub struct Components {
    values: Vec<(String, f64)>,
}

impl PartialEq for Components {
    /// NaN (no value) equals NaN here: two results without a value are the same result.
    fn eq(&self, other: &Self) -> bool {
        self.values.len() == other.values.len()
            && self.iter().all(|(k, v)| {
                other
                    .get(k)
                    .is_some_and(|w| w == v || (w.is_nan() && v.is_nan()))
            })
    }
}

impl Components {
    /// The value of the component named `key` (e.g. `heat_x`).
    pub fn get(&self, key: &str) -> Option<f64> {
        self.values.iter().find(|(k, _)| k == key).map(|&(_, v)| v)
    }

    /// (name, value) of every component, in the order of [`Transport::ALL`].
    pub fn iter(&self) -> impl Iterator<Item = (&str, f64)> {
        self.values.iter().map(|(k, v)| (k.as_str(), *v))
    }

    pub(crate) fn push(&mut self, key: &str, value: f64) {
        self.values.push((key.to_string(), value));
    }
}

impl Serialize for Components {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.values.len()))?;
        for (k, v) in &self.values {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for Components {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Values;
        impl<'de> Visitor<'de> for Values {
            type Value = Components;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an object of per-component values")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut out = Components::default();
                // a component without a value (no plateau) is written null: read back as NaN
                while let Some((k, v)) = map.next_entry::<String, Option<f64>>()? {
                    out.values.push((k, v.unwrap_or(f64::NAN)));
                }
                Ok(out)
            }
        }
        deserializer.deserialize_map(Values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_lists_every_coefficient_once_in_declaration_order() {
        for (i, t) in Transport::ALL.into_iter().enumerate() {
            assert_eq!(t as usize, i, "{t}");
            assert_eq!(Transport::from_key(t.key()), Some(t));
        }
        assert_eq!(Transport::from_key("pressure"), None);
    }

    #[test]
    fn component_keys_name_every_component_of_a_multi_component_coefficient() {
        for t in Transport::ALL {
            let d = t.descriptor();
            let parts = match d.source {
                Source::Positions { axes } => axes.len(),
                Source::Helfand { components, .. } => components.len(),
            };
            let want = if parts > 1 { parts } else { 0 };
            assert_eq!(d.component_keys.len(), want, "{t}");
        }
    }

    #[test]
    fn by_transport_serializes_present_entries_in_order_and_ignores_foreign_keys() {
        let m: ByTransport<u32> = [(Transport::HeatConductivity, 3), (Transport::Diffusion, 1)]
            .into_iter()
            .collect();
        let json = serde_json::to_string(&m).unwrap();
        assert_eq!(json, r#"{"diffusion":1,"heat_conductivity":3}"#);
        let back: ByTransport<u32> =
            serde_json::from_str(r#"{"recordings":["a"],"diffusion":1,"heat_conductivity":3}"#)
                .unwrap();
        assert_eq!(back, m);
        assert_eq!(m.get(Transport::ShearViscosity), None);
        assert_eq!(m[Transport::HeatConductivity], 3);
    }

    #[test]
    fn an_unknown_coefficient_name_is_an_error() {
        let e = serde_json::from_str::<Transport>(r#""viscosity""#).unwrap_err();
        assert!(
            e.to_string().contains("unknown coefficient 'viscosity'"),
            "{e}"
        );
    }
}
