//! Units at the edges: quantity strings such as `"0.005 in"` or `"0.005 deg"` to SI, and SI
//! values back to display units. The only module that knows unit names.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Physical dimension of a source (and of its tolerance).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dimension {
    /// Metres inside the program.
    Length,
    /// Radians inside the program.
    Angle,
}

crate::keyword::keywords!(Dimension "dimension": Length "length", Angle "angle");

/// A length unit for input and display.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum LengthUnit {
    /// Metre.
    #[serde(rename = "m")]
    M,
    /// Centimetre (the unit of some CAD programs' scripting interfaces).
    #[serde(rename = "cm")]
    Cm,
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
            LengthUnit::Cm => 1e-2,
            LengthUnit::Mm => 1e-3,
            LengthUnit::Um => 1e-6,
            LengthUnit::In => 0.0254,
        }
    }

    /// The unit's symbol as written in files and reports.
    pub fn symbol(self) -> &'static str {
        match self {
            LengthUnit::M => "m",
            LengthUnit::Cm => "cm",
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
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

/// A unit of either dimension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    /// A length unit.
    Length(LengthUnit),
    /// An angle unit.
    Angle(AngleUnit),
}

impl Unit {
    /// The dimension it measures.
    pub fn dimension(self) -> Dimension {
        match self {
            Unit::Length(_) => Dimension::Length,
            Unit::Angle(_) => Dimension::Angle,
        }
    }

    /// SI units (metres or radians) per unit.
    pub fn si(self) -> f64 {
        match self {
            Unit::Length(u) => u.metres(),
            Unit::Angle(u) => u.radians(),
        }
    }

    /// The unit's symbol as written in files and reports.
    pub fn symbol(self) -> &'static str {
        match self {
            Unit::Length(u) => u.symbol(),
            Unit::Angle(u) => u.symbol(),
        }
    }
}

impl fmt::Display for Unit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.symbol())
    }
}

impl FromStr for Unit {
    type Err = QuantityError;

    /// A unit symbol: `m`, `cm`, `mm`, `um` (or `µm`), `in`, `rad`, `mrad`, `deg`, `arcsec`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(match s {
            "m" => Unit::Length(LengthUnit::M),
            "cm" => Unit::Length(LengthUnit::Cm),
            "mm" => Unit::Length(LengthUnit::Mm),
            // Both code points for the micro sign are in use: U+00B5 and U+03BC.
            "um" | "\u{b5}m" | "\u{3bc}m" => Unit::Length(LengthUnit::Um),
            "in" => Unit::Length(LengthUnit::In),
            "rad" => Unit::Angle(AngleUnit::Rad),
            "mrad" => Unit::Angle(AngleUnit::Mrad),
            "deg" => Unit::Angle(AngleUnit::Deg),
            "arcsec" => Unit::Angle(AngleUnit::Arcsec),
            _ => return Err(QuantityError::UnknownUnit(s.to_string())),
        })
    }
}

/// `FromStr` for the unit type of one dimension: a unit of the other dimension is a
/// [`QuantityError::WrongDimension`].
macro_rules! unit_of_dimension {
    ($ty:ident, $dim:ident) => {
        impl FromStr for $ty {
            type Err = QuantityError;

            /// A unit symbol of this dimension.
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                match s.parse::<Unit>()? {
                    Unit::$dim(u) => Ok(u),
                    _ => Err(QuantityError::WrongDimension {
                        expected: Dimension::$dim,
                        unit: s.to_string(),
                    }),
                }
            }
        }
    };
}
unit_of_dimension!(LengthUnit, Length);
unit_of_dimension!(AngleUnit, Angle);

impl DisplayUnits {
    /// The default unit of dimension `dim`: what a bare number in a file is taken to be in.
    pub fn unit(&self, dim: Dimension) -> Unit {
        match dim {
            Dimension::Length => Unit::Length(self.length),
            Dimension::Angle => Unit::Angle(self.angle),
        }
    }
}

/// Why a quantity string could not be read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum QuantityError {
    /// Nothing but white space.
    Empty,
    /// No number where one should start (`"mm"`, `"abc"`).
    MissingNumber,
    /// A unit symbol this crate does not know.
    UnknownUnit(String),
    /// A known unit of the other dimension (`"3 mm"` where an angle is expected).
    WrongDimension {
        /// The dimension that was expected.
        expected: Dimension,
        /// The unit that was found.
        unit: String,
    },
    /// Infinite or NaN, or too large for a 64-bit float.
    NonFinite,
    /// A ratio (`"35 mm/rad"`) whose parts are not `length unit / unit of the parameter`.
    BadRatio,
}

impl fmt::Display for QuantityError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            QuantityError::Empty => f.write_str("the value is empty"),
            QuantityError::MissingNumber => f.write_str("a number must come first"),
            QuantityError::UnknownUnit(u) => write!(
                f,
                "unknown unit {u:?}; lengths: {}; angles: {}",
                unit_list(Dimension::Length),
                unit_list(Dimension::Angle)
            ),
            QuantityError::WrongDimension { expected, unit } => {
                let other = match expected {
                    Dimension::Length => Dimension::Angle,
                    Dimension::Angle => Dimension::Length,
                };
                write!(
                    f,
                    "{unit} is {} unit; {} units: {}",
                    article_name(other),
                    dimension_name(*expected),
                    unit_list(*expected)
                )
            }
            QuantityError::NonFinite => f.write_str("the number is not finite"),
            QuantityError::BadRatio => f.write_str(
                "a sensitivity is a number, optionally followed by `length unit/parameter unit`",
            ),
        }
    }
}

impl std::error::Error for QuantityError {}

/// `"length"` or `"angle"`.
pub fn dimension_name(dim: Dimension) -> &'static str {
    crate::keyword::Keyword::word(dim)
}

/// `"a length"` or `"an angle"`, for messages.
pub fn article_name(dim: Dimension) -> &'static str {
    match dim {
        Dimension::Length => "a length",
        Dimension::Angle => "an angle",
    }
}

/// A typical tolerance of dimension `dim`, written as a file would (`"0.127 mm"`, `"0.005 deg"`).
pub fn example(dim: Dimension) -> &'static str {
    match dim {
        Dimension::Length => "0.127 mm",
        Dimension::Angle => "0.005 deg",
    }
}

/// The unit symbols of dimension `dim`, comma separated.
pub fn unit_list(dim: Dimension) -> &'static str {
    match dim {
        Dimension::Length => "m, cm, mm, um, in",
        Dimension::Angle => "rad, mrad, deg, arcsec",
    }
}

/// What a number in a problem file stands for, and so the units it may be written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// A length or an angle: `"0.005 in"`, `"1e-4 rad"`, `"5um"`, `"-90 deg"`. A bare number is
    /// in the default unit of the dimension.
    Of(Dimension),
    /// A sensitivity: output length per unit error of a parameter of this dimension, `"35
    /// mm/rad"`, `"0.6 mm/mm"`, to metres per metre or metres per radian. A bare number is in the
    /// default length unit per the default unit of the parameter's dimension: a plain ratio for a
    /// length parameter, mm per degree for an angle parameter with the default units.
    LengthPer(Dimension),
}

impl Quantity {
    /// The SI value of one written unit as `times / per`: the unit written after the number
    /// (`written`, trimmed), or the default units when none is.
    fn unit_si(self, written: &str, defaults: &DisplayUnits) -> Result<(f64, f64), QuantityError> {
        match self {
            Quantity::Of(dim) => {
                let unit = if written.is_empty() {
                    defaults.unit(dim)
                } else {
                    of_dimension(written.parse()?, written, dim)?
                };
                Ok((unit.si(), 1.0))
            }
            Quantity::LengthPer(parameter) => {
                let (output, input) = if written.is_empty() {
                    (defaults.unit(Dimension::Length), defaults.unit(parameter))
                } else {
                    let (num, den) = written.split_once('/').ok_or(QuantityError::BadRatio)?;
                    let (num, den): (Unit, Unit) = (num.trim().parse()?, den.trim().parse()?);
                    (
                        of_dimension(num, num.symbol(), Dimension::Length)?,
                        of_dimension(den, den.symbol(), parameter)?,
                    )
                };
                Ok((output.si(), input.si()))
            }
        }
    }
}

/// A number written without a unit, of `quantity` in the default units `defaults`, to SI.
pub fn bare_to_si(
    value: f64,
    quantity: Quantity,
    defaults: &DisplayUnits,
) -> Result<f64, QuantityError> {
    let (times, per) = quantity.unit_si("", defaults)?;
    finite(value * times / per)
}

/// A number with an optional unit (`"0.005 in"`, `"35 mm/rad"`, `"2"`) of `quantity`, to SI
/// (metres, radians, or metres per metre or per radian). A number without a unit takes the
/// default units `defaults`.
///
/// ```
/// use tolalloc::units::Dimension::{Angle, Length};
/// use tolalloc::units::{parse_to_si, DisplayUnits, Quantity};
/// let units = DisplayUnits::default(); // mm and deg
/// assert_eq!(parse_to_si("0.005 in", Quantity::Of(Length), &units), Ok(0.005 * 0.0254));
/// assert_eq!(parse_to_si("2", Quantity::Of(Length), &units), Ok(2e-3));
/// assert!(parse_to_si("3 mm", Quantity::Of(Angle), &units).is_err());
/// assert_eq!(parse_to_si("35 mm/rad", Quantity::LengthPer(Angle), &units), Ok(0.035));
/// assert_eq!(parse_to_si("-1", Quantity::LengthPer(Length), &units), Ok(-1.0));
/// ```
pub fn parse_to_si(
    text: &str,
    quantity: Quantity,
    defaults: &DisplayUnits,
) -> Result<f64, QuantityError> {
    let (value, written) = split_number(text)?;
    let (times, per) = quantity.unit_si(written, defaults)?;
    finite(value * times / per)
}

/// `unit` if it is of dimension `expected`; otherwise an error naming it as `shown`.
fn of_dimension(unit: Unit, shown: &str, expected: Dimension) -> Result<Unit, QuantityError> {
    if unit.dimension() == expected {
        Ok(unit)
    } else {
        Err(QuantityError::WrongDimension {
            expected,
            unit: shown.to_string(),
        })
    }
}

fn finite(value: f64) -> Result<f64, QuantityError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(QuantityError::NonFinite)
    }
}

/// Splits `" 1.5e-3 mm "` into `(1.5e-3, "mm")`: the longest leading decimal number, then the
/// trimmed rest. Only plain decimal notation is a number, so `"inf"` and `"nan"` never are.
fn split_number(text: &str) -> Result<(f64, &str), QuantityError> {
    let s = text.trim();
    if s.is_empty() {
        return Err(QuantityError::Empty);
    }
    let b = s.as_bytes();
    let digits = |mut i: usize| {
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        i
    };
    let mut i = usize::from(matches!(b[0], b'+' | b'-'));
    let unsigned = &s[i..];
    // Byte-wise, so a multi-byte character after the sign cannot split a slice.
    let head = unsigned.as_bytes().get(..3);
    if ["inf", "nan"]
        .iter()
        .any(|w| head.is_some_and(|h| h.eq_ignore_ascii_case(w.as_bytes())))
    {
        return Err(QuantityError::NonFinite);
    }
    let int_end = digits(i);
    let mut mantissa_digits = int_end - i;
    i = int_end;
    if i < b.len() && b[i] == b'.' {
        let frac_end = digits(i + 1);
        mantissa_digits += frac_end - (i + 1);
        i = frac_end;
    }
    if mantissa_digits == 0 {
        return Err(QuantityError::MissingNumber);
    }
    // An exponent only counts with at least one digit, so "2 em" is not read as "2e" + "m".
    if i < b.len() && matches!(b[i], b'e' | b'E') {
        let j = i + 1 + usize::from(i + 1 < b.len() && matches!(b[i + 1], b'+' | b'-'));
        let exp_end = digits(j);
        if exp_end > j {
            i = exp_end;
        }
    }
    let value: f64 = s[..i].parse().map_err(|_| QuantityError::MissingNumber)?;
    Ok((finite(value)?, s[i..].trim()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const MM: DisplayUnits = DisplayUnits {
        length: LengthUnit::Mm,
        angle: AngleUnit::Deg,
    };

    fn len(s: &str) -> Result<f64, QuantityError> {
        parse_to_si(s, Quantity::Of(Dimension::Length), &MM)
    }

    fn ang(s: &str) -> Result<f64, QuantityError> {
        parse_to_si(s, Quantity::Of(Dimension::Angle), &MM)
    }

    /// Equal to within a few ulps: a unit factor such as 1e-6 is not exact in binary.
    fn close(got: Result<f64, QuantityError>, want: f64) {
        let got = got.expect("a quantity");
        assert!(
            (got - want).abs() <= 4.0 * f64::EPSILON * want.abs(),
            "{got} != {want}"
        );
    }

    #[test]
    fn lengths_follow_their_definitions() {
        // 1 in = 25.4 mm exactly (international inch, 1959).
        assert_eq!(len("0.005 in"), Ok(0.005 * 0.0254));
        assert!((len("1 in").unwrap() - len("25.4 mm").unwrap()).abs() < 1e-18);
        assert_eq!(len("0.127 mm"), Ok(0.127e-3));
        close(len("5 um"), 5e-6);
        close(len("5 µm"), 5e-6);
        close(len("5um"), 5e-6);
        assert_eq!(len("0.5 m"), Ok(0.5));
        assert_eq!(len("-431.8 mm"), Ok(-431.8e-3));
    }

    #[test]
    fn angles_follow_their_definitions() {
        use std::f64::consts::PI;
        // 1 deg = π/180 rad; 1 arcsec = 1/3600 deg; 1 mrad = 1e-3 rad.
        assert_eq!(ang("1e-4 rad"), Ok(1e-4));
        assert_eq!(ang("2 mrad"), Ok(2e-3));
        assert_eq!(ang("0.005 deg"), Ok(0.005 * PI / 180.0));
        assert!((ang("10 arcsec").unwrap() - 10.0 / 3600.0 * PI / 180.0).abs() < 1e-20);
        assert!((ang("3600 arcsec").unwrap() - ang("1 deg").unwrap()).abs() < 1e-16);
        assert_eq!(ang("-90 deg"), Ok(-PI / 2.0));
    }

    #[test]
    fn bare_numbers_take_the_default_unit() {
        assert_eq!(len("2"), Ok(2e-3));
        assert_eq!(ang("180"), Ok(std::f64::consts::PI));
        let inch = DisplayUnits {
            length: LengthUnit::In,
            angle: AngleUnit::Rad,
        };
        assert_eq!(
            parse_to_si("2", Quantity::Of(Dimension::Length), &inch),
            Ok(2.0 * 0.0254)
        );
        assert_eq!(
            bare_to_si(0.5, Quantity::Of(Dimension::Angle), &inch),
            Ok(0.5)
        );
        assert_eq!(
            bare_to_si(1.0, Quantity::Of(Dimension::Length), &MM),
            Ok(1e-3)
        );
    }

    #[test]
    fn bad_quantities_say_why() {
        assert_eq!(
            len("0.1 furlong"),
            Err(QuantityError::UnknownUnit("furlong".into()))
        );
        assert_eq!(len("mm"), Err(QuantityError::MissingNumber));
        assert_eq!(len(""), Err(QuantityError::Empty));
        assert_eq!(len(".e3 mm"), Err(QuantityError::MissingNumber));
        assert_eq!(
            ang("3 mm"),
            Err(QuantityError::WrongDimension {
                expected: Dimension::Angle,
                unit: "mm".into()
            })
        );
        assert_eq!(len("inf mm"), Err(QuantityError::NonFinite));
        assert_eq!(len("-NaN"), Err(QuantityError::NonFinite));
        assert_eq!(len("1e999 mm"), Err(QuantityError::NonFinite));
        assert_eq!(
            bare_to_si(f64::NAN, Quantity::Of(Dimension::Length), &MM),
            Err(QuantityError::NonFinite)
        );
        // The exponent needs digits: "2 em" is 2 in an unknown unit "em".
        assert_eq!(len("2em"), Err(QuantityError::UnknownUnit("em".into())));
        assert_eq!(len("1.5e-3 m"), Ok(1.5e-3));
    }

    #[test]
    fn sensitivities_are_output_length_per_parameter_unit() {
        use std::f64::consts::PI;
        let s = |t: &str, d| parse_to_si(t, Quantity::LengthPer(d), &MM);
        assert_eq!(s("35 mm/rad", Dimension::Angle), Ok(0.035));
        assert!((s("1 mm/deg", Dimension::Angle).unwrap() - 1e-3 * 180.0 / PI).abs() < 1e-15);
        assert_eq!(s("0.5 mm/mm", Dimension::Length), Ok(0.5));
        assert_eq!(s("-1", Dimension::Length), Ok(-1.0));
        // A bare sensitivity of an angle parameter is mm per degree with the default units.
        assert_eq!(
            s("2", Dimension::Angle),
            bare_to_si(2.0, Quantity::LengthPer(Dimension::Angle), &MM)
        );
        close(s("2", Dimension::Angle), 2e-3 * 180.0 / PI);
        assert!(s("1 mm/mm", Dimension::Angle).is_err());
        assert!(s("1 deg/deg", Dimension::Angle).is_err());
        assert_eq!(s("1 mm", Dimension::Length), Err(QuantityError::BadRatio));
    }

    proptest::proptest! {
        #[test]
        fn any_text_is_a_value_or_an_error(text in "\\PC{0,12}") {
            for dim in [Dimension::Length, Dimension::Angle] {
                if let Ok(v) = parse_to_si(&text, Quantity::Of(dim), &MM) {
                    proptest::prop_assert!(v.is_finite());
                }
                if let Ok(v) = parse_to_si(&text, Quantity::LengthPer(dim), &MM) {
                    proptest::prop_assert!(v.is_finite());
                }
            }
        }
    }

    #[test]
    fn unit_names_parse() {
        assert_eq!("in".parse::<LengthUnit>(), Ok(LengthUnit::In));
        assert_eq!("cm".parse::<LengthUnit>(), Ok(LengthUnit::Cm));
        assert_eq!(LengthUnit::Cm.metres(), 1e-2);
        assert_eq!("arcsec".parse::<AngleUnit>(), Ok(AngleUnit::Arcsec));
        assert!("deg".parse::<LengthUnit>().is_err());
        assert!("furlong".parse::<AngleUnit>().is_err());
    }
}
