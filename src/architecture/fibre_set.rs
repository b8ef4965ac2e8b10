//! Digitized fibre sets and their CSV format.
//!
//! See `docs/fibre-format.md` for the format as documented for users.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use nalgebra::Vector3;

/// Distance below which two consecutive points of a fibre count as coincident (metres).
pub const COINCIDENT_TOLERANCE: f64 = 1e-9;

/// Largest coordinate magnitude accepted (metres): beyond it distances, lengths and volumes
/// of the fit could overflow to infinity.
pub const MAX_COORDINATE: f64 = 1e6;

/// Region name given to rows of a file without a `region` column (or with an empty cell).
pub const DEFAULT_REGION: &str = "default";

/// Length unit of the coordinates in a fibre file.
///
/// # Examples
/// ```
/// use myolattice::architecture::{FibreSet, LengthUnit};
/// assert_eq!("mm".parse::<LengthUnit>().unwrap(), LengthUnit::Millimetre);
/// assert_eq!(LengthUnit::default(), LengthUnit::Metre);
/// // the same file read in millimetres is the metre reading scaled by the unit's factor
/// let csv = "layer,fibre,point,x,y,z\n0,0,0,0,0,0\n0,0,1,12,0,0\n0,1,0,0,5,0\n0,1,1,12,5,0\n\
///            1,0,0,0,0,3\n1,0,1,12,0,3\n1,1,0,0,5,3\n1,1,1,12,5,3\n";
/// let m = &FibreSet::parse_csv(csv, "f.csv", LengthUnit::Metre).unwrap()[0];
/// let mm = &FibreSet::parse_csv(csv, "f.csv", LengthUnit::Millimetre).unwrap()[0];
/// let f = LengthUnit::Millimetre.to_metres();
/// assert_eq!(mm.layers[1].fibres[1].points[1], m.layers[1].fibres[1].points[1] * f);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LengthUnit {
    /// SI metres (the default).
    #[default]
    Metre,
    /// Millimetres (converted to metres on reading).
    Millimetre,
}

impl LengthUnit {
    /// Factor that converts a value in this unit into metres.
    pub fn to_metres(self) -> f64 {
        match self {
            LengthUnit::Metre => 1.0,
            LengthUnit::Millimetre => 1e-3,
        }
    }
}

/// A length unit name that is neither metres nor millimetres.
///
/// # Examples
/// ```
/// use myolattice::architecture::LengthUnit;
/// let e = "cubits".parse::<LengthUnit>().unwrap_err();
/// assert_eq!(e.to_string(), "unknown length unit 'cubits' (use m or mm)");
/// ```
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown length unit '{0}' (use m or mm)")]
pub struct UnknownLengthUnit(pub String);

impl std::str::FromStr for LengthUnit {
    type Err = UnknownLengthUnit;
    fn from_str(s: &str) -> Result<Self, UnknownLengthUnit> {
        match s.trim().to_ascii_lowercase().as_str() {
            "m" | "metre" | "metres" | "meter" | "meters" => Ok(LengthUnit::Metre),
            "mm" | "millimetre" | "millimetres" | "millimeter" | "millimeters" => {
                Ok(LengthUnit::Millimetre)
            }
            other => Err(UnknownLengthUnit(other.to_string())),
        }
    }
}

/// Error while reading or validating a fibre set. Every variant names the file
/// and the row (line number in the file; the header is row 1).
///
/// # Examples
/// ```
/// use myolattice::architecture::{FibreSet, FibreSetError, LengthUnit};
/// // row 3 (the header is row 1) has a non-numeric y
/// let csv = "layer,fibre,point,x,y,z\n0,0,0,0,0,0\n0,0,1,1,two,0\n";
/// let err = FibreSet::parse_csv(csv, "arm.csv", LengthUnit::Metre).unwrap_err();
/// assert!(matches!(err, FibreSetError::BadValue { row: 3, field: "y", .. }));
/// assert_eq!(err.to_string(), "arm.csv: row 3, field 'y': cannot parse 'two' as a number");
/// // a missing column is reported against the header row
/// let err = FibreSet::parse_csv("layer,fibre,point,x,y\n", "arm.csv", LengthUnit::Metre).unwrap_err();
/// assert!(matches!(err, FibreSetError::MissingColumn { column: "z", .. }));
/// ```
#[derive(Debug, thiserror::Error)]
pub enum FibreSetError {
    /// The file could not be opened or read.
    #[error("{file}: cannot read")]
    Io {
        /// File name.
        file: String,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The CSV itself is malformed (e.g. a row with the wrong number of fields).
    #[error("{file}: row {row}: malformed CSV: {message}")]
    Csv {
        /// File name.
        file: String,
        /// Row (line) number.
        row: u64,
        /// Message of the CSV parser.
        message: String,
    },
    /// A required column is missing from the header.
    #[error("{file}: row 1 (header): missing column '{column}' (required: layer,fibre,point,x,y,z; optional: region)")]
    MissingColumn {
        /// File name.
        file: String,
        /// The missing column.
        column: &'static str,
    },
    /// A column appears twice in the header.
    #[error("{file}: row 1 (header): column '{column}' appears twice")]
    DuplicateColumn {
        /// File name.
        file: String,
        /// The repeated column.
        column: String,
    },
    /// A field could not be parsed.
    #[error("{file}: row {row}, field '{field}': cannot parse '{value}' as {expected}")]
    BadValue {
        /// File name.
        file: String,
        /// Row (line) number.
        row: u64,
        /// Column name.
        field: &'static str,
        /// The text found.
        value: String,
        /// What was expected.
        expected: &'static str,
    },
    /// A coordinate is NaN or infinite.
    #[error("{file}: row {row}, field '{field}': value '{value}' is not finite")]
    NonFinite {
        /// File name.
        file: String,
        /// Row (line) number.
        row: u64,
        /// Column name.
        field: &'static str,
        /// The text found.
        value: String,
    },
    /// A coordinate beyond `MAX_COORDINATE` = 10⁶ m (after unit conversion).
    #[error("{file}: row {row}, field '{field}': coordinate {value} m is beyond ±1e6 m")]
    TooLarge {
        /// File name.
        file: String,
        /// Row (line) number.
        row: u64,
        /// Column name.
        field: &'static str,
        /// The coordinate (m).
        value: f64,
    },
    /// Two rows carry the same (region, layer, fibre, point) indices.
    #[error("{file}: row {row}: duplicate index (region '{region}', layer {layer}, fibre {fibre}, point {point}) already given in row {first_row}")]
    DuplicateIndex {
        /// File name.
        file: String,
        /// Row of the second occurrence.
        row: u64,
        /// Row of the first occurrence.
        first_row: u64,
        /// Region.
        region: String,
        /// Layer index.
        layer: i64,
        /// Fibre index.
        fibre: i64,
        /// Point index.
        point: i64,
    },
    /// A fibre has fewer than 2 points.
    #[error("{file}: row {row}: fibre {fibre} of layer {layer} (region '{region}') has only {count} point; a fibre needs at least 2")]
    TooFewPoints {
        /// File name.
        file: String,
        /// Row of the fibre's point.
        row: u64,
        /// Region.
        region: String,
        /// Layer index.
        layer: i64,
        /// Fibre index.
        fibre: i64,
        /// Number of points found.
        count: usize,
    },
    /// Two consecutive points of a fibre coincide.
    #[error("{file}: rows {row_a} and {row}: consecutive points {point_a} and {point} of fibre {fibre} in layer {layer} (region '{region}') coincide (distance {distance:e} m)")]
    CoincidentPoints {
        /// File name.
        file: String,
        /// Row of the first point.
        row_a: u64,
        /// Row of the second point.
        row: u64,
        /// Region.
        region: String,
        /// Layer index.
        layer: i64,
        /// Fibre index.
        fibre: i64,
        /// Index of the first point.
        point_a: i64,
        /// Index of the second point.
        point: i64,
        /// Their distance in metres.
        distance: f64,
    },
    /// A layer has a single fibre: no direction across fibres can be defined.
    #[error("{file}: row {row}: layer {layer} (region '{region}') has only one fibre (fibre {fibre}); a layer needs at least 2")]
    SingleFibreLayer {
        /// File name.
        file: String,
        /// First row of the layer's only fibre.
        row: u64,
        /// Region.
        region: String,
        /// Layer index.
        layer: i64,
        /// Fibre index.
        fibre: i64,
    },
    /// A region has a single layer: no direction across layers can be defined.
    #[error("{file}: row {row}: region '{region}' has only one layer (layer {layer}); a region needs at least 2")]
    SingleLayer {
        /// File name.
        file: String,
        /// First row of the layer.
        row: u64,
        /// Region.
        region: String,
        /// Layer index.
        layer: i64,
    },
    /// The file has a header but no data rows.
    #[error("{file}: no data rows after the header")]
    Empty {
        /// File name.
        file: String,
    },
}

/// One digitized fibre: its points in order of their point index.
///
/// # Examples
/// ```
/// use myolattice::architecture::Fibre;
/// use nalgebra::Vector3;
/// // a 3-4-5 right triangle's legs: polyline length 3 + 4, chord 5
/// let f = Fibre::from_points(7, vec![Vector3::zeros(), Vector3::new(3.0, 0.0, 0.0), Vector3::new(3.0, 4.0, 0.0)]);
/// assert_eq!(f.point_ids, [0, 1, 2]);
/// assert_eq!(f.polyline_length(), 7.0);
/// assert_eq!((f.points[2] - f.points[0]).norm(), 5.0);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Fibre {
    /// Fibre index as in the file.
    pub id: i64,
    /// Point indices as in the file (increasing).
    pub point_ids: Vec<i64>,
    /// Points in metres.
    pub points: Vec<Vector3<f64>>,
    /// Source row of each point (0 when not read from a file).
    pub rows: Vec<u64>,
}

impl Fibre {
    /// A fibre from points (indices 0, 1, …; rows unknown).
    pub fn from_points(id: i64, points: Vec<Vector3<f64>>) -> Self {
        let n = points.len();
        Self {
            id,
            point_ids: (0..n as i64).collect(),
            points,
            rows: vec![0; n],
        }
    }

    /// Polyline length (sum of chord lengths) in metres.
    pub fn polyline_length(&self) -> f64 {
        self.points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
    }
}

/// One layer: its fibres in order of their fibre index.
///
/// # Examples
/// ```
/// use myolattice::architecture::{FibreSet, LengthUnit};
/// // layers and fibres are ordered by index whatever the row order in the file
/// let csv = "layer,fibre,point,x,y,z\n5,1,0,0,1,1\n5,1,1,2,1,1\n5,0,0,0,0,1\n5,0,1,2,0,1\n\
///            2,0,0,0,0,0\n2,0,1,2,0,0\n2,1,0,0,1,0\n2,1,1,2,1,0\n";
/// let set = &FibreSet::parse_csv(csv, "f.csv", LengthUnit::Metre).unwrap()[0];
/// let ids: Vec<i64> = set.layers.iter().map(|l| l.id).collect();
/// assert_eq!(ids, [2, 5]);
/// let top = &set.layers[1];
/// assert_eq!(top.fibres.iter().map(|f| f.id).collect::<Vec<_>>(), [0, 1]);
/// assert_eq!(top.fibres[0].rows, [4, 5]); // source rows are kept
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    /// Layer index as in the file.
    pub id: i64,
    /// Fibres, ordered by index.
    pub fibres: Vec<Fibre>,
}

/// A digitized fibre set of one region: layers ordered by index.
///
/// # Examples
/// ```
/// use myolattice::architecture::{FibreSet, LengthUnit};
/// let csv = "layer,fibre,point,x,y,z\n\
///            0,0,0,0,0,0\n0,0,1,10,0,0\n0,1,0,0,5,0\n0,1,1,10,5,0\n\
///            1,0,0,0,0,5\n1,0,1,10,0,5\n1,1,0,0,5,5\n1,1,1,10,5,5\n";
/// let sets = FibreSet::parse_csv(csv, "inline.csv", LengthUnit::Millimetre).unwrap();
/// assert_eq!(sets.len(), 1);
/// assert_eq!(sets[0].layers.len(), 2);
/// assert!((sets[0].layers[0].fibres[0].points[1].x - 0.010).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct FibreSet {
    /// Region name ([`DEFAULT_REGION`] if the file has no region column).
    pub region: String,
    /// Layers, ordered by index.
    pub layers: Vec<Layer>,
}

type Grouped = BTreeMap<i64, BTreeMap<i64, BTreeMap<i64, (Vector3<f64>, u64)>>>;

impl FibreSet {
    /// Parses fibre CSV text (`file` only names the source in errors).
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::{FibreSet, FibreSetError, LengthUnit};
    /// // rows 2 and 4 give the same (layer, fibre, point)
    /// let csv = "layer,fibre,point,x,y,z\n0,0,0,0,0,0\n0,0,1,1,0,0\n0,0,0,2,0,0\n";
    /// let err = FibreSet::parse_csv(csv, "dup.csv", LengthUnit::Metre).unwrap_err();
    /// assert!(matches!(err, FibreSetError::DuplicateIndex { row: 4, first_row: 2, .. }));
    /// // a region column splits the file into one set per region, in order of first appearance
    /// let mut two = String::from("region,layer,fibre,point,x,y,z\n");
    /// for r in ["b", "a"] { for l in 0..2 { for f in 0..2 { for p in 0..2 {
    ///     two += &format!("{r},{l},{f},{p},{p},{f},{l}\n");
    /// }}}}
    /// let sets = FibreSet::parse_csv(&two, "two.csv", LengthUnit::Metre).unwrap();
    /// assert_eq!(sets.iter().map(|s| s.region.as_str()).collect::<Vec<_>>(), ["b", "a"]);
    /// assert!(sets.iter().all(|s| s.point_count() == 8));
    /// ```
    pub fn parse_csv(text: &str, file: &str, unit: LengthUnit) -> Result<Vec<Self>, FibreSetError> {
        let f = || file.to_string();
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .flexible(false)
            .from_reader(text.as_bytes());
        let columns = {
            let headers = rdr.headers().map_err(|e| csv_error(file, &e, 1))?.clone();
            let mut map: BTreeMap<String, usize> = BTreeMap::new();
            for (i, h) in headers.iter().enumerate() {
                let key = h.trim().trim_start_matches('\u{feff}').to_ascii_lowercase();
                if map.insert(key.clone(), i).is_some() {
                    return Err(FibreSetError::DuplicateColumn {
                        file: f(),
                        column: key,
                    });
                }
            }
            let need = |c: &'static str| {
                map.get(c).copied().ok_or(FibreSetError::MissingColumn {
                    file: f(),
                    column: c,
                })
            };
            Columns {
                layer: need("layer")?,
                fibre: need("fibre")?,
                point: need("point")?,
                x: need("x")?,
                y: need("y")?,
                z: need("z")?,
                region: map.get("region").copied(),
            }
        };
        let scale = unit.to_metres();
        let mut regions: Vec<(String, Grouped)> = Vec::new();
        let mut record = csv::StringRecord::new();
        loop {
            let more = rdr
                .read_record(&mut record)
                .map_err(|e| csv_error(file, &e, 0))?;
            if !more {
                break;
            }
            let row = record.position().map(|p| p.line()).unwrap_or(0);
            let int = |idx: usize, field: &'static str| -> Result<i64, FibreSetError> {
                let s = record.get(idx).unwrap_or("");
                s.parse::<i64>().map_err(|_| FibreSetError::BadValue {
                    file: f(),
                    row,
                    field,
                    value: s.to_string(),
                    expected: "an integer index",
                })
            };
            let num = |idx: usize, field: &'static str| -> Result<f64, FibreSetError> {
                let s = record.get(idx).unwrap_or("");
                let v = s.parse::<f64>().map_err(|_| FibreSetError::BadValue {
                    file: f(),
                    row,
                    field,
                    value: s.to_string(),
                    expected: "a number",
                })?;
                if !v.is_finite() {
                    return Err(FibreSetError::NonFinite {
                        file: f(),
                        row,
                        field,
                        value: s.to_string(),
                    });
                }
                Ok(v * scale)
            };
            let layer = int(columns.layer, "layer")?;
            let fibre = int(columns.fibre, "fibre")?;
            let point = int(columns.point, "point")?;
            let p = Vector3::new(
                num(columns.x, "x")?,
                num(columns.y, "y")?,
                num(columns.z, "z")?,
            );
            let region = columns
                .region
                .and_then(|i| record.get(i))
                .filter(|s| !s.is_empty())
                .unwrap_or(DEFAULT_REGION)
                .to_string();
            let slot = match regions.iter().position(|(r, _)| *r == region) {
                Some(i) => i,
                None => {
                    regions.push((region.clone(), BTreeMap::new()));
                    regions.len() - 1
                }
            };
            let entry = regions[slot]
                .1
                .entry(layer)
                .or_default()
                .entry(fibre)
                .or_default();
            if let Some((_, first_row)) = entry.get(&point) {
                return Err(FibreSetError::DuplicateIndex {
                    file: f(),
                    row,
                    first_row: *first_row,
                    region,
                    layer,
                    fibre,
                    point,
                });
            }
            entry.insert(point, (p, row));
        }
        if regions.is_empty() {
            return Err(FibreSetError::Empty { file: f() });
        }
        let mut out = Vec::with_capacity(regions.len());
        for (region, grouped) in regions {
            let mut layers = Vec::with_capacity(grouped.len());
            for (layer_id, fibres) in grouped {
                let mut fs = Vec::with_capacity(fibres.len());
                for (fibre_id, points) in fibres {
                    let fib = Fibre {
                        id: fibre_id,
                        point_ids: points.keys().copied().collect(),
                        points: points.values().map(|v| v.0).collect(),
                        rows: points.values().map(|v| v.1).collect(),
                    };
                    fs.push(fib);
                }
                layers.push(Layer {
                    id: layer_id,
                    fibres: fs,
                });
            }
            let set = FibreSet { region, layers };
            set.validate_named(file, false)?;
            out.push(set);
        }
        Ok(out)
    }

    /// Checks the structural rules (≥ 2 layers, ≥ 2 fibres per layer, ≥ 2 points
    /// per fibre, finite points, no coincident consecutive points).
    ///
    /// The interpolating CVSF ([`super::Cvsf::new`]) needs all of them; the smoothing
    /// one merges close points and needs only [`FibreSet::validate_structure`].
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::{FibreSet, FibreSetError, LengthUnit};
    /// // one layer only: no direction across layers
    /// let csv = "layer,fibre,point,x,y,z\n4,0,0,0,0,0\n4,0,1,9,0,0\n4,1,0,0,5,0\n4,1,1,9,5,0\n";
    /// let err = FibreSet::parse_csv(csv, "flat.csv", LengthUnit::Millimetre)
    ///     .and_then(|s| s[0].validate().map(|_| s))
    ///     .unwrap_err();
    /// assert!(matches!(err, FibreSetError::SingleLayer { layer: 4, row: 2, .. }));
    /// assert!(err.to_string().starts_with("flat.csv: row 2: region 'default' has only one layer"));
    /// ```
    pub fn validate(&self) -> Result<(), FibreSetError> {
        self.validate_named("<fibre set>", true)
    }

    /// [`FibreSet::validate`] without the rule on coincident consecutive points
    /// (the reader applies only these rules: coincident points are merged by the
    /// smoothing CVSF and refused by the interpolating one).
    pub fn validate_structure(&self) -> Result<(), FibreSetError> {
        self.validate_named("<fibre set>", false)
    }

    fn validate_named(&self, file: &str, coincident: bool) -> Result<(), FibreSetError> {
        let f = || file.to_string();
        for layer in &self.layers {
            for fib in &layer.fibres {
                if fib.points.len() < 2 {
                    return Err(FibreSetError::TooFewPoints {
                        file: f(),
                        row: fib.rows.first().copied().unwrap_or(0),
                        region: self.region.clone(),
                        layer: layer.id,
                        fibre: fib.id,
                        count: fib.points.len(),
                    });
                }
                for (i, p) in fib.points.iter().enumerate() {
                    if let Some(c) = (0..3).find(|&c| !p[c].is_finite()) {
                        return Err(FibreSetError::NonFinite {
                            file: f(),
                            row: fib.rows[i],
                            field: ["x", "y", "z"][c],
                            value: p[c].to_string(),
                        });
                    }
                    if let Some(c) = (0..3).find(|&c| p[c].abs() > MAX_COORDINATE) {
                        return Err(FibreSetError::TooLarge {
                            file: f(),
                            row: fib.rows[i],
                            field: ["x", "y", "z"][c],
                            value: p[c],
                        });
                    }
                }
                for i in 1..fib.points.len() {
                    if !coincident {
                        break;
                    }
                    let d = (fib.points[i] - fib.points[i - 1]).norm();
                    if d <= COINCIDENT_TOLERANCE {
                        return Err(FibreSetError::CoincidentPoints {
                            file: f(),
                            row_a: fib.rows[i - 1],
                            row: fib.rows[i],
                            region: self.region.clone(),
                            layer: layer.id,
                            fibre: fib.id,
                            point_a: fib.point_ids[i - 1],
                            point: fib.point_ids[i],
                            distance: d,
                        });
                    }
                }
            }
            if layer.fibres.len() < 2 {
                let fib = layer.fibres.first();
                return Err(FibreSetError::SingleFibreLayer {
                    file: f(),
                    row: fib.and_then(|x| x.rows.first().copied()).unwrap_or(0),
                    region: self.region.clone(),
                    layer: layer.id,
                    fibre: fib.map(|x| x.id).unwrap_or(0),
                });
            }
        }
        if self.layers.len() < 2 {
            let layer = self.layers.first();
            return Err(FibreSetError::SingleLayer {
                file: f(),
                row: layer
                    .and_then(|l| l.fibres.first())
                    .and_then(|x| x.rows.first().copied())
                    .unwrap_or(0),
                region: self.region.clone(),
                layer: layer.map(|l| l.id).unwrap_or(0),
            });
        }
        Ok(())
    }

    /// Total number of digitized points.
    pub fn point_count(&self) -> usize {
        self.layers
            .iter()
            .flat_map(|l| &l.fibres)
            .map(|f| f.points.len())
            .sum()
    }

    /// Total number of fibres.
    pub fn fibre_count(&self) -> usize {
        self.layers.iter().map(|l| l.fibres.len()).sum()
    }

    /// Axis-aligned bounding box (min, max) of all points.
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::{FibreSet, LengthUnit};
    /// use nalgebra::Vector3;
    /// # let mut csv = String::from("layer,fibre,point,x,y,z\n");
    /// # for l in 0..3 { for f in 0..3 { for p in 0..4 {
    /// #     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
    /// # }}}
    /// let set = FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap().remove(0);
    /// let (lo, hi) = set.bounding_box();
    /// assert_eq!(lo, Vector3::zeros());
    /// assert!((hi - Vector3::new(0.03, 0.01, 0.008)).norm() < 1e-15);
    /// assert_eq!((set.fibre_count(), set.point_count()), (9, 36));
    /// ```
    pub fn bounding_box(&self) -> (Vector3<f64>, Vector3<f64>) {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for p in self
            .layers
            .iter()
            .flat_map(|l| &l.fibres)
            .flat_map(|f| &f.points)
        {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        (lo, hi)
    }

    /// Writes CSV text (header `region,layer,fibre,point,x,y,z`, metres) for several sets.
    ///
    /// `comment` lines are written first, each prefixed with `# `.
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::{FibreSet, LengthUnit};
    /// # let mut csv = String::from("layer,fibre,point,x,y,z\n");
    /// # for l in 0..3 { for f in 0..3 { for p in 0..4 {
    /// #     csv += &format!("{l},{f},{p},{},{},{}\n", 10 * p, 5 * f, 4 * l);
    /// # }}}
    /// let sets = FibreSet::parse_csv(&csv, "box.csv", LengthUnit::Millimetre).unwrap();
    /// let text = FibreSet::to_csv_string(&sets, &["from box.csv"]);
    /// assert!(text.starts_with("# from box.csv\nregion,layer,fibre,point,x,y,z\n"));
    /// // read back (metres): the same points (these are exact in 8 decimals of a metre)
    /// let back = FibreSet::parse_csv(&text, "copy.csv", LengthUnit::Metre).unwrap();
    /// assert_eq!(back[0].layers[2].fibres[1].points, sets[0].layers[2].fibres[1].points);
    /// assert_eq!(back[0].point_count(), 36);
    /// ```
    pub fn to_csv_string(sets: &[FibreSet], comment: &[&str]) -> String {
        let mut s = String::new();
        for c in comment {
            let _ = writeln!(s, "# {c}");
        }
        s.push_str("region,layer,fibre,point,x,y,z\n");
        for set in sets {
            for layer in &set.layers {
                for fib in &layer.fibres {
                    for (pid, p) in fib.point_ids.iter().zip(&fib.points) {
                        let _ = writeln!(
                            s,
                            "{},{},{},{},{:.8},{:.8},{:.8}",
                            set.region, layer.id, fib.id, pid, p.x, p.y, p.z
                        );
                    }
                }
            }
        }
        s
    }
}

struct Columns {
    layer: usize,
    fibre: usize,
    point: usize,
    x: usize,
    y: usize,
    z: usize,
    region: Option<usize>,
}

fn csv_error(file: &str, e: &csv::Error, fallback_row: u64) -> FibreSetError {
    let row = e.position().map(|p| p.line()).unwrap_or(fallback_row);
    let message = match e.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!("expected {expected_len} fields, found {len}"),
        _ => e.to_string(),
    };
    FibreSetError::Csv {
        file: file.to_string(),
        row,
        message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn huge_coordinates_are_rejected() {
        // Found while writing the fuzz checks (fuzz/regressions/fibre_csv/huge_coordinates.csv):
        // finite but huge coordinates passed, and the fibres' lengths were infinite.
        let mut text = String::from("layer,fibre,point,x,y,z\n");
        for l in 0..2 {
            for f in 0..2 {
                text += &format!("{l},{f},0,-1e300,{f},{l}\n{l},{f},1,1e300,{f},{l}\n");
            }
        }
        let e = FibreSet::parse_csv(&text, "f.csv", LengthUnit::Metre).unwrap_err();
        assert!(
            matches!(
                e,
                FibreSetError::TooLarge {
                    row: 2,
                    field: "x",
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("beyond"), "{e}");
        // 1000 km is still accepted; in millimetres the limit scales
        let ok = text.replace("1e300", "1e6");
        let sets = FibreSet::parse_csv(&ok, "f.csv", LengthUnit::Metre).unwrap();
        let len = sets[0].layers[0].fibres[0].polyline_length();
        assert_eq!(len, 2e6);
        assert!(FibreSet::parse_csv(&ok, "f.csv", LengthUnit::Millimetre).is_ok());
        let far = text.replace("1e300", "1e10");
        assert!(FibreSet::parse_csv(&far, "f.csv", LengthUnit::Millimetre).is_err());
    }
}
