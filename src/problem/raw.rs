//! The problem file as written: serde structs that mirror the TOML one to one.
//!
//! Nothing here is checked beyond TOML types and key names (every struct denies unknown keys);
//! values that need a line number in a later message are kept [`Spanned`]. Quantities stay
//! strings or numbers until validation knows which dimension and default unit they take.

use crate::keyword::{Keyword, keywords};
use crate::kinematics::{Convention, JointKind};
use crate::measures::Measure;
use crate::units::Dimension;
use serde::Deserialize;
use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use std::fmt;
use std::marker::PhantomData;
use std::ops::Range;
use toml::Spanned;

/// A quantity as written: a bare number or a string such as `"0.005 in"` (or `"exact"`).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum RawQty {
    Number(f64),
    Text(String),
}

impl fmt::Display for RawQty {
    /// As it would appear in the file, so a message can quote it.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RawQty::Number(v) => f.write_str(&num(*v)),
            // Quoted and escaped: a control character in a message would garble the terminal.
            RawQty::Text(s) => write!(f, "{s:?}"),
        }
    }
}

impl<'de> Deserialize<'de> for RawQty {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = RawQty;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a number or a quantity string such as \"0.127 mm\" or \"0.005 deg\"")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<RawQty, E> {
                Ok(RawQty::Number(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<RawQty, E> {
                Ok(RawQty::Number(v as f64))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<RawQty, E> {
                Ok(RawQty::Number(v))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<RawQty, E> {
                Ok(RawQty::Text(v.to_string()))
            }
        }
        deserializer.deserialize_any(V)
    }
}

pub(crate) type Qty = Spanned<RawQty>;

/// The one key of the table toml hands a date-time over as (`toml_datetime`'s private name).
pub(crate) const DATETIME: &str = "$__toml_private_datetime";

/// What the elements of a fixed-length list stand for, as a message shows them: `[min, max]`.
pub(crate) trait Labels {
    const LABELS: &'static str;
}

#[derive(Debug)]
pub(crate) struct MinMax;
impl Labels for MinMax {
    const LABELS: &'static str = "[min, max]";
}

#[derive(Debug)]
pub(crate) struct MinMaxBound;
impl Labels for MinMaxBound {
    const LABELS: &'static str = "[t_min, t_max]";
}

#[derive(Debug)]
pub(crate) struct Xyz;
impl Labels for Xyz {
    const LABELS: &'static str = "[x, y, z]";
}

#[derive(Debug)]
pub(crate) struct Rpy;
impl Labels for Rpy {
    const LABELS: &'static str = "[roll, pitch, yaw]";
}

/// A list of exactly `N` values.
///
/// serde's `[T; N]` reads `N` elements and stops, and toml's array deserializer does not check
/// that its visitor took every element, so `[1, 2, 3]` read as `[T; 2]` is `[1, 2]` without a
/// word. This reads the first `N` elements, counts the rest, and rejects any length but `N`.
#[derive(Debug)]
pub(crate) struct Fixed<T, const N: usize, L>(pub [T; N], PhantomData<L>);

impl<'de, T: Deserialize<'de>, const N: usize, L: Labels> Deserialize<'de> for Fixed<T, N, L> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct V<T, const N: usize, L>(PhantomData<(T, L)>);
        impl<'de, T: Deserialize<'de>, const N: usize, L: Labels> Visitor<'de> for V<T, N, L> {
            type Value = Fixed<T, N, L>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "a list of {N} values {}", L::LABELS)
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut items = Vec::with_capacity(N);
                while items.len() < N {
                    match seq.next_element()? {
                        Some(v) => items.push(v),
                        None => break,
                    }
                }
                let mut len = items.len();
                // A short list has ended already; a full one may go on.
                if len == N {
                    while seq.next_element::<de::IgnoredAny>()?.is_some() {
                        len += 1;
                    }
                }
                match <[T; N]>::try_from(items) {
                    Ok(array) if len == N => Ok(Fixed(array, PhantomData)),
                    _ => Err(de::Error::invalid_length(len, &self)),
                }
            }
        }
        deserializer.deserialize_seq(V(PhantomData))
    }
}

/// Joint limits `[min, max]`.
pub(crate) type QtyPair = Spanned<Fixed<Qty, 2, MinMax>>;
/// Allocation bounds `[t_min, t_max]`.
pub(crate) type QtyBounds = Fixed<Qty, 2, MinMaxBound>;

/// A TOML table read as a list of entries in file order (the crate enables toml's
/// `preserve_order`), so named poses keep the order they are written in.
#[derive(Debug)]
pub(crate) struct Entries<V>(pub Vec<(String, V)>);

impl<'de, V: Deserialize<'de>> Deserialize<'de> for Entries<V> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Vis<V>(std::marker::PhantomData<V>);
        impl<'de, V: Deserialize<'de>> Visitor<'de> for Vis<V> {
            type Value = Entries<V>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a table")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Entries<V>, A::Error> {
                let mut out = Vec::new();
                while let Some(key) = map.next_key::<String>()? {
                    // toml hands a date-time over as a table with one private key.
                    if key == DATETIME {
                        return Err(de::Error::invalid_type(
                            de::Unexpected::Other("a date-time"),
                            &self,
                        ));
                    }
                    out.push((key, map.next_value()?));
                }
                Ok(Entries(out))
            }
        }
        deserializer.deserialize_map(Vis(std::marker::PhantomData))
    }
}

/// A pose as written: joint values in chain order, or a table of them by joint name.
///
/// The values of a list carry no span: spans cost more than all the rest of reading a long pose
/// list, and a message finds its value's place again with [`RawPose::value_span`].
#[derive(Debug)]
pub(crate) enum RawPose {
    List(Vec<RawQty>),
    Table(Entries<Qty>),
}

impl RawPose {
    /// Where value `j` of a listed pose stands in `text`, given the span of the whole pose: the
    /// pose's text read again as a TOML array, with spans this time (the whole pose if that
    /// fails, which it cannot for text that was read as an array before).
    pub(crate) fn value_span(text: &str, pose: Range<usize>, j: usize) -> Range<usize> {
        #[derive(Deserialize)]
        struct Array {
            v: Vec<Spanned<de::IgnoredAny>>,
        }
        const KEY: &str = "v = ";
        let Some(array) = text.get(pose.clone()) else {
            return pose;
        };
        match toml::from_str::<Array>(&format!("{KEY}{array}")) {
            Ok(a) => a.v.get(j).map_or(pose.clone(), |value| {
                let at = value.span();
                pose.start + at.start - KEY.len()..pose.start + at.end - KEY.len()
            }),
            Err(_) => pose,
        }
    }
}

impl<'de> Deserialize<'de> for RawPose {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawPose;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a list of joint values (or a table of them by joint name)")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<RawPose, A::Error> {
                let mut out = Vec::new();
                while let Some(v) = seq.next_element()? {
                    out.push(v);
                }
                Ok(RawPose::List(out))
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<RawPose, A::Error> {
                Entries::deserialize(de::value::MapAccessDeserializer::new(map)).map(RawPose::Table)
            }
        }
        deserializer.deserialize_any(V)
    }
}

/// The shape of a task region's point set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum TaskShape {
    Box,
    Cylinder,
    Sphere,
}

keywords!(TaskShape "shape": Box "box", Cylinder "cylinder", Sphere "sphere");

/// How a task region constrains the tool's orientation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum TaskOrientation {
    Free,
    Fixed,
    Cone,
}

keywords!(TaskOrientation "orientation": Free "free", Fixed "fixed", Cone "cone");

/// A [`Keyword`] as read from the file: from a string only.
///
/// Deriving `Deserialize` on an enum would also take a TOML table (`{ modified = ... }`) and
/// answer other types in serde's words ("wanted string or table"); a keyword is only ever a
/// string, and a message lists the words.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Word<T>(pub T);

impl<'de, T: Keyword> Deserialize<'de> for Word<T> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct V<T>(PhantomData<T>);
        impl<T: Keyword> Visitor<'_> for V<T> {
            type Value = Word<T>;
            /// "`paper`, `worst-case` or `rss`".
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(&T::listed("`"))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Word<T>, E> {
                T::from_word(v)
                    .map(Word)
                    .ok_or_else(|| E::invalid_value(de::Unexpected::Str(v), &self))
            }
        }
        deserializer.deserialize_str(V(PhantomData))
    }
}

/// Passes a derived struct's visitor on with every way in but a table shut.
///
/// A derived struct also accepts a sequence of its fields in order (`tool = [[0, 0, 100]]`),
/// and, like `[T; N]`, ignores elements past its last field. Every struct below is written
/// `#[serde(remote = "Self")]` and implements `Deserialize` through [`table`], which wraps the
/// deserializer in this, so a struct is only ever read from a table.
struct OnlyTable<D>(D);

/// The visitor of a struct, accepting a map only; anything else is reported as the wrong type,
/// in the struct's own `expecting` words.
struct TableVisitor<V>(V);

impl<'de, V: Visitor<'de>> Visitor<'de> for TableVisitor<V> {
    type Value = V::Value;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.expecting(f)
    }
    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
        self.0.visit_map(map)
    }
}

impl<'de, D: Deserializer<'de>> Deserializer<'de> for OnlyTable<D> {
    type Error = D::Error;
    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, D::Error> {
        self.0.deserialize_any(visitor)
    }
    fn deserialize_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, D::Error> {
        self.0
            .deserialize_struct(name, fields, TableVisitor(visitor))
    }
    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
        ignored_any
    }
}

/// `Deserialize` for structs written `#[serde(remote = "Self")]`: the derived code, table only.
macro_rules! table {
    ($($name:ident $(<$t:ident>)?),* $(,)?) => {$(
        impl<'de $(, $t: Deserialize<'de>)?> Deserialize<'de> for $name $(<$t>)? {
            fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
                $name::deserialize(OnlyTable(deserializer))
            }
        }
    )*};
}

table!(
    RawWorkspace,
    RawTask,
    RawConfiguration,
    RawSearch,
    RawCoverage,
    RawCertify,
    RawProblem,
    RawUnits,
    RawChain,
    RawFrame,
    RawLink,
    RawClasses<T>,
    RawJointTable<T>,
    RawPoses,
    RawRandom,
    RawAnalysis,
    RawAllocation,
    RawCost,
    RawLinear,
    RawParameter,
    RawCase,
    RawTolerancesJson,
    RawToleranceJson,
    RawCalibration,
    RawNoise,
);

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(expecting = "a problem file: a table with [chain] or [linear], [tolerances], ...")]
pub(crate) struct RawProblem {
    pub name: Option<Spanned<String>>,
    pub description: Option<String>,
    pub source: Option<String>,
    pub units: Option<RawUnits>,
    pub chain: Option<Spanned<RawChain>>,
    pub linear: Option<Spanned<RawLinear>>,
    pub tolerances: Option<Spanned<RawClasses<RawQty>>>,
    pub poses: Option<Spanned<RawPoses>>,
    pub analysis: Option<RawAnalysis>,
    pub allocation: Option<Spanned<RawAllocation>>,
    pub workspace: Option<Spanned<RawWorkspace>>,
    pub calibration: Option<Spanned<RawCalibration>>,
}

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(expecting = "a table such as { length = \"mm\", angle = \"deg\" }")]
pub(crate) struct RawUnits {
    pub length: Option<Spanned<String>>,
    pub angle: Option<Spanned<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(
    expecting = "a table [chain] with `convention` and [[chain.links]], or with `urdf`, `base_link` and `tip_link`"
)]
pub(crate) struct RawChain {
    pub convention: Option<Word<Convention>>,
    pub base: Option<RawFrame>,
    pub tool: Option<RawFrame>,
    pub links: Option<Spanned<Vec<Spanned<RawLink>>>>,
    /// A URDF file, relative to the problem file.
    pub urdf: Option<Spanned<String>>,
    pub base_link: Option<Spanned<String>>,
    pub tip_link: Option<Spanned<String>>,
    /// Joint limits of a URDF chain by joint name, overriding the file's.
    pub limits: Option<Spanned<Entries<QtyPair>>>,
}

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(expecting = "a table such as { xyz = [0, 0, 100], rpy = [0, 0, 0] }")]
pub(crate) struct RawFrame {
    pub xyz: Option<Fixed<Qty, 3, Xyz>>,
    pub rpy: Option<Fixed<Qty, 3, Rpy>>,
}

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(expecting = "a link: a table with `alpha`, `a`, `d` and `theta` ([[chain.links]])")]
pub(crate) struct RawLink {
    pub alpha: Qty,
    pub a: Qty,
    pub d: Qty,
    pub theta: Qty,
    pub joint: Option<Word<JointKind>>,
    pub limits: Option<QtyPair>,
}

/// A value per tolerance class, then per-source overrides: the shape shared by `[tolerances]`,
/// `[allocation.bounds]` and `[allocation.cost]`.
#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(expecting = "a table of classes (`length`, `angle`, ...) and `parameters`")]
pub(crate) struct RawClasses<T> {
    pub length: Option<Spanned<T>>,
    pub angle: Option<Spanned<T>>,
    pub joint_offset: Option<Spanned<T>>,
    pub joint_offset_linear: Option<Spanned<T>>,
    pub tool: Option<Spanned<T>>,
    pub joint_resolution: Option<Spanned<T>>,
    pub joint_resolution_linear: Option<Spanned<T>>,
    pub parameters: Option<Entries<Spanned<T>>>,
    /// A URDF chain's sources by joint: one table per joint, keyed by component.
    pub joints: Option<Entries<RawJointTable<T>>>,
}

/// One joint's values by component: `[tolerances.joints.elbow_joint]` with `x`, `rz`, ...
#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(
    expecting = "a table of a joint's components (`x`, `y`, `z`, `rx`, `ry`, `rz`, `offset`, `resolution`)"
)]
pub(crate) struct RawJointTable<T> {
    pub x: Option<Spanned<T>>,
    pub y: Option<Spanned<T>>,
    pub z: Option<Spanned<T>>,
    pub rx: Option<Spanned<T>>,
    pub ry: Option<Spanned<T>>,
    pub rz: Option<Spanned<T>>,
    pub offset: Option<Spanned<T>>,
    pub resolution: Option<Spanned<T>>,
}

impl<T> RawJointTable<T> {
    /// The components given, in source order, by name.
    pub fn entries(&self) -> Vec<(&'static str, &Spanned<T>)> {
        [
            ("x", &self.x),
            ("y", &self.y),
            ("z", &self.z),
            ("rx", &self.rx),
            ("ry", &self.ry),
            ("rz", &self.rz),
            ("offset", &self.offset),
            ("resolution", &self.resolution),
        ]
        .into_iter()
        .filter_map(|(k, v)| v.as_ref().map(|v| (k, v)))
        .collect()
    }
}

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(expecting = "a table with `list`, `named` or `random`")]
pub(crate) struct RawPoses {
    pub list: Option<Vec<Spanned<RawPose>>>,
    pub named: Option<Entries<Spanned<RawPose>>>,
    pub random: Option<Spanned<RawRandom>>,
}

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(expecting = "a table such as { count = 100, seed = 1 }")]
pub(crate) struct RawRandom {
    pub count: Spanned<i64>,
    pub seed: Option<u64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum RawDistribution {
    Uniform,
    Normal,
}

keywords!(RawDistribution "distribution": Uniform "uniform", Normal "normal");

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(expecting = "a table such as { measure = \"rss\", distribution = \"normal\", k = 3 }")]
pub(crate) struct RawAnalysis {
    pub measure: Option<Word<Measure>>,
    pub distribution: Option<Word<RawDistribution>>,
    pub k: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(
    expecting = "a table [workspace] with `joints` or [workspace.task], and optionally `tolerance`, `max_rounds`, [workspace.search], [workspace.coverage], [workspace.certify]"
)]
pub(crate) struct RawWorkspace {
    pub joints: Option<Spanned<Entries<QtyPair>>>,
    pub task: Option<Spanned<RawTask>>,
    pub tolerance: Option<Spanned<f64>>,
    pub max_rounds: Option<Spanned<i64>>,
    pub search: Option<Spanned<RawSearch>>,
    pub coverage: Option<Spanned<RawCoverage>>,
    pub certify: Option<Spanned<RawCertify>>,
}

/// Unit vectors and axes: plain numbers.
pub(crate) type RawDirection = Spanned<Fixed<Spanned<f64>, 3, Xyz>>;

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(
    expecting = "a table [workspace.task] such as { shape = \"box\", min = [...], max = [...] }"
)]
pub(crate) struct RawTask {
    pub shape: Spanned<Word<TaskShape>>,
    pub min: Option<Spanned<Fixed<Qty, 3, Xyz>>>,
    pub max: Option<Spanned<Fixed<Qty, 3, Xyz>>>,
    pub base: Option<Spanned<Fixed<Qty, 3, Xyz>>>,
    pub axis: Option<RawDirection>,
    pub radius: Option<Qty>,
    pub height: Option<Qty>,
    pub centre: Option<Spanned<Fixed<Qty, 3, Xyz>>>,
    pub orientation: Option<Spanned<Word<TaskOrientation>>>,
    pub rpy: Option<Spanned<Fixed<Qty, 3, Rpy>>>,
    pub direction: Option<RawDirection>,
    pub tool_axis: Option<RawDirection>,
    pub half_angle: Option<Qty>,
    pub samples: Option<Spanned<i64>>,
    pub configuration: Option<Spanned<RawConfiguration>>,
}

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(expecting = "a table with `signs` (and `about`) or `ranges`")]
pub(crate) struct RawConfiguration {
    pub signs: Option<Spanned<Entries<Spanned<String>>>>,
    pub about: Option<Spanned<Entries<Qty>>>,
    pub ranges: Option<Spanned<Entries<QtyPair>>>,
}

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(expecting = "a table such as { starts = 1000, local_searches = 16, maxima = 4, seed = 0 }")]
pub(crate) struct RawSearch {
    pub starts: Option<Spanned<i64>>,
    pub local_searches: Option<Spanned<i64>>,
    pub maxima: Option<Spanned<i64>>,
    pub seed: Option<Spanned<i64>>,
}

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(expecting = "a table such as { samples = 100000, seed = 1 }")]
pub(crate) struct RawCoverage {
    pub samples: Option<Spanned<i64>>,
    pub seed: Option<Spanned<i64>>,
}

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(expecting = "a table such as { gap = 0.01, max_boxes = 1000000, max_seconds = 10 }")]
pub(crate) struct RawCertify {
    pub gap: Option<Spanned<f64>>,
    pub max_boxes: Option<Spanned<i64>>,
    pub max_seconds: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(
    expecting = "a table [allocation] with `target`, [allocation.bounds] and [allocation.cost]"
)]
pub(crate) struct RawAllocation {
    pub measure: Option<Word<Measure>>,
    pub target: Qty,
    pub target_orientation: Option<Qty>,
    pub target_repeatability: Option<Qty>,
    pub free_joint_resolution: Option<Spanned<bool>>,
    pub fixed: Option<Vec<Spanned<String>>>,
    pub bounds: Option<Spanned<RawClasses<QtyBounds>>>,
    pub cost: Option<Spanned<RawClasses<RawCost>>>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum RawCostModel {
    Reciprocal,
    ReciprocalPower,
    Exponential,
    MichaelSiddall,
}

keywords!(RawCostModel "cost model": Reciprocal "reciprocal", ReciprocalPower "reciprocal-power",
    Exponential "exponential", MichaelSiddall "michael-siddall");

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(
    expecting = "a cost model such as { model = \"reciprocal\", a = 1, b = 0.05, unit = \"mm\" }"
)]
pub(crate) struct RawCost {
    pub model: Word<RawCostModel>,
    pub a: Option<Spanned<f64>>,
    pub b: Option<Spanned<f64>>,
    pub k: Option<Spanned<f64>>,
    pub m: Option<Spanned<f64>>,
    pub unit: Option<Spanned<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(expecting = "a table [linear] with `parameters` and [[linear.cases]]")]
pub(crate) struct RawLinear {
    pub parameters: Spanned<Vec<Spanned<RawParameter>>>,
    pub cases: Spanned<Vec<Spanned<RawCase>>>,
}

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(
    expecting = "a parameter such as { name = \"housing\", dimension = \"length\", tolerance = \"0.05 mm\" }"
)]
pub(crate) struct RawParameter {
    pub name: Spanned<String>,
    pub dimension: Word<Dimension>,
    pub tolerance: Qty,
}

#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(expecting = "a case: a table with `name` and `rows` ([[linear.cases]])")]
pub(crate) struct RawCase {
    pub name: Spanned<String>,
    pub rows: Spanned<Vec<Spanned<Vec<Qty>>>>,
}

/// The JSON tolerance list written by `tolalloc allocate --format json`; other keys are ignored.
#[derive(Debug, Deserialize)]
#[serde(remote = "Self")]
#[serde(expecting = "a JSON object with a `tolerances` list")]
pub(crate) struct RawTolerancesJson {
    pub tolerances: Vec<RawToleranceJson>,
    /// The allocation's status (`solved`, `unverified`, `infeasible`, ...), when written by
    /// `allocate`.
    pub status: Option<String>,
    /// The name of the problem the allocation was made for.
    pub problem: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(remote = "Self")]
#[serde(expecting = "an object such as {\"name\": \"a2\", \"value\": 0.05, \"unit\": \"mm\"}")]
pub(crate) struct RawToleranceJson {
    pub name: String,
    /// `null` makes the source exact.
    pub value: Option<f64>,
    pub unit: Option<String>,
}

/// A number as a person would write it: at most 9 decimals, no trailing zeros; very small and
/// very large numbers with an exponent and at most 7 significant digits.
pub(crate) fn num(v: f64) -> String {
    if !v.is_finite() {
        return v.to_string();
    }
    if v != 0.0 && !(1e-4..1e9).contains(&v.abs()) {
        // The shortest text that reads back as `v` (a subnormal 1.265e-320 is not 1.264808e-320),
        // unless rounding to 7 digits is shorter.
        let shortest = format!("{v:e}");
        let s = format!("{v:.6e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
        let rounded = format!("{mantissa}e{exponent}");
        return if shortest.len() <= rounded.len() {
            shortest
        } else {
            rounded
        };
    }
    let s = format!("{v:.9}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// `[calibration]`: what is identified, from which poses and measurements.
#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(
    expecting = "a table [calibration] with `sources`, [calibration.poses], and optionally `measure`, `rank_tolerance`, [calibration.noise]"
)]
pub(crate) struct RawCalibration {
    /// `"theta"`, `"static"`, or a list of source and group names; checked in validation.
    pub sources: Spanned<toml::Value>,
    pub poses: Spanned<RawPoses>,
    pub measure: Option<Word<crate::calibration::Measured>>,
    pub rank_tolerance: Option<Spanned<f64>>,
    pub noise: Option<Spanned<RawNoise>>,
}

/// `[calibration.noise]`: per axis, as a bound or a σ.
#[derive(Debug, Deserialize)]
#[serde(remote = "Self", deny_unknown_fields)]
#[serde(
    expecting = "a table such as { kind = \"bound\", position = \"0.02 mm\", orientation = \"0.001 deg\" }"
)]
pub(crate) struct RawNoise {
    pub kind: Option<Word<crate::calibration::NoiseKind>>,
    pub position: Option<Qty>,
    pub orientation: Option<Qty>,
}
