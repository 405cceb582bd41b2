//! Units at the edges: quantity strings such as `"0.005 in"` or `"0.005 deg"` to SI, and SI
//! values back to display units. The only module that knows unit names.

use crate::error_model::Dimension;
use serde::{Deserialize, Serialize};
use std::fmt;

/// A length unit for input and display.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum LengthUnit {
    /// Metre.
    #[serde(rename = "m")]
    M,
    /// Millimetre.
    #[serde(rename = "mm")]
    Mm,
    /// Micrometre.
    #[serde(rename = "um")]
    Um,
    /// Inch (25.4 mm exactly).
    #[serde(rename = "in")]
    In,
}

/// An angle unit for input and display.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum AngleUnit {
    /// Radian.
    #[serde(rename = "rad")]
    Rad,
    /// Milliradian.
    #[serde(rename = "mrad")]
    Mrad,
    /// Degree.
    #[serde(rename = "deg")]
    Deg,
    /// Arc second.
    #[serde(rename = "arcsec")]
    Arcsec,
}

impl LengthUnit {
    /// Metres per unit.
    pub fn metres(self) -> f64 {
        match self {
            LengthUnit::M => 1.0,
            LengthUnit::Mm => 1e-3,
            LengthUnit::Um => 1e-6,
            LengthUnit::In => 0.0254,
        }
    }

    /// The unit's symbol as written in files and reports.
    pub fn symbol(self) -> &'static str {
        match self {
            LengthUnit::M => "m",
            LengthUnit::Mm => "mm",
            LengthUnit::Um => "um",
            LengthUnit::In => "in",
        }
    }

    /// `value` (SI) in this unit.
    pub fn from_si(self, value: f64) -> f64 {
        value / self.metres()
    }
}

impl AngleUnit {
    /// Radians per unit.
    pub fn radians(self) -> f64 {
        match self {
            AngleUnit::Rad => 1.0,
            AngleUnit::Mrad => 1e-3,
            AngleUnit::Deg => std::f64::consts::PI / 180.0,
            AngleUnit::Arcsec => std::f64::consts::PI / 648_000.0,
        }
    }

    /// The unit's symbol as written in files and reports.
    pub fn symbol(self) -> &'static str {
        match self {
            AngleUnit::Rad => "rad",
            AngleUnit::Mrad => "mrad",
            AngleUnit::Deg => "deg",
            AngleUnit::Arcsec => "arcsec",
        }
    }

    /// `value` (SI) in this unit.
    pub fn from_si(self, value: f64) -> f64 {
        value / self.radians()
    }
}

/// The units a problem is displayed in (and the default for unitless quantities in its file).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct DisplayUnits {
    /// For lengths.
    pub length: LengthUnit,
    /// For angles.
    pub angle: AngleUnit,
}

impl Default for DisplayUnits {
    fn default() -> Self {
        DisplayUnits {
            length: LengthUnit::Mm,
            angle: AngleUnit::Deg,
        }
    }
}

impl DisplayUnits {
    /// `value` (SI) of dimension `dim` in display units.
    pub fn from_si(&self, dim: Dimension, value: f64) -> f64 {
        match dim {
            Dimension::Length => self.length.from_si(value),
            Dimension::Angle => self.angle.from_si(value),
        }
    }

    /// The display symbol of dimension `dim`.
    pub fn symbol(&self, dim: Dimension) -> &'static str {
        match dim {
            Dimension::Length => self.length.symbol(),
            Dimension::Angle => self.angle.symbol(),
        }
    }
}

impl fmt::Display for LengthUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.symbol())
    }
}

impl fmt::Display for AngleUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.symbol())
    }
}
