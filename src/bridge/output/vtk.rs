//! VTK XML PolyData (`.vtp`) frames and `.pvd` collections, for ParaView and VTK's readers.
//!
//! A [`PolyData`] is points, vertex cells (one point each), line cells (polylines of two or more
//! points) and named arrays per point and per cell. VTK numbers the cells of a PolyData vertices
//! first, then lines, so a cell-data array has one tuple per vertex followed by one per line.
//!
//! Encodings ([`Encoding`]): `Ascii` writes numbers as text (`format="ascii"`, shortest
//! round-trip decimal form, so values read back exactly); `Binary` writes each array inline as
//! base64 (`format="binary"`, little-endian, uncompressed, a `UInt64` byte-count header encoded
//! together with the data, as VTK's own writer does). Inline base64 was chosen over appended raw
//! binary because the file stays well-formed XML (any XML tool can open it) while VTK, ParaView
//! and meshio all read it; it costs a third more bytes than raw.

use super::{check_length, write_file, OutputError};
use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// How the arrays of a `.vtp` file are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// Numbers as text: readable, largest.
    Ascii,
    /// Inline base64 of little-endian binary: exact, about 1/3 larger than raw bytes.
    Binary,
}

/// The values of one named array: one tuple per point (point data) or per cell (cell data).
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// One `Float64` per tuple.
    Scalar(Vec<f64>),
    /// Three `Float64` components per tuple.
    Vector(Vec<[f64; 3]>),
    /// One `Int32` per tuple (flags, small counts).
    Int32(Vec<i32>),
    /// One `Int64` per tuple (ids, indices).
    Int64(Vec<i64>),
}

impl Values {
    /// Number of tuples.
    pub fn len(&self) -> usize {
        match self {
            Values::Scalar(v) => v.len(),
            Values::Vector(v) => v.len(),
            Values::Int32(v) => v.len(),
            Values::Int64(v) => v.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A named array of point or cell data.
#[derive(Debug, Clone, PartialEq)]
pub struct DataArray {
    pub name: String,
    pub values: Values,
}

impl DataArray {
    pub fn scalar(name: &str, values: &[f64]) -> DataArray {
        DataArray::new(name, Values::Scalar(values.to_vec()))
    }

    pub fn vector(name: &str, values: &[[f64; 3]]) -> DataArray {
        DataArray::new(name, Values::Vector(values.to_vec()))
    }

    pub fn int32(name: &str, values: Vec<i32>) -> DataArray {
        DataArray::new(name, Values::Int32(values))
    }

    pub fn int64(name: &str, values: Vec<i64>) -> DataArray {
        DataArray::new(name, Values::Int64(values))
    }

    fn new(name: &str, values: Values) -> DataArray {
        DataArray {
            name: name.to_string(),
            values,
        }
    }
}

/// A VTK PolyData: points, vertex and line cells, point and cell data.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PolyData {
    /// Point coordinates, m.
    pub points: Vec<[f64; 3]>,
    /// Vertex cells: the point index of each.
    pub vertices: Vec<usize>,
    /// Line cells: the point indices of each polyline (two or more).
    pub lines: Vec<Vec<usize>>,
    /// One tuple per point.
    pub point_data: Vec<DataArray>,
    /// One tuple per cell: vertices first, then lines.
    pub cell_data: Vec<DataArray>,
}

impl PolyData {
    /// Number of cells (vertices + lines), the tuple count of every cell-data array.
    pub fn cell_count(&self) -> usize {
        self.vertices.len() + self.lines.len()
    }

    /// Checks what a reader would trip over: array lengths, non-finite values, point indices
    /// out of range, lines of fewer than two points, empty or repeated array names.
    pub fn validate(&self) -> Result<(), OutputError> {
        check_finite_vectors("points", &self.points)?;
        let n = self.points.len();
        for (k, &p) in self.vertices.iter().enumerate() {
            check_index(&format!("vertex cell {k}"), p, n)?;
        }
        for (k, line) in self.lines.iter().enumerate() {
            if line.len() < 2 {
                return Err(OutputError::invalid(
                    format!("line cell {k}"),
                    format!("has {} point(s); a line needs at least 2", line.len()),
                ));
            }
            for &p in line {
                check_index(&format!("line cell {k}"), p, n)?;
            }
        }
        check_arrays(&self.point_data, "point", n)?;
        check_arrays(&self.cell_data, "cell", self.cell_count())
    }
}

/// Writes `data` as a VTK XML PolyData file (`.vtp`). Nothing is written if `data` is invalid.
pub fn write_vtp(path: &Path, data: &PolyData, encoding: Encoding) -> Result<(), OutputError> {
    data.validate()?;
    let mut xml = String::new();
    xml.push_str("<?xml version=\"1.0\"?>\n");
    xml.push_str(
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">\n  <PolyData>\n",
    );
    let _ = writeln!(
        xml,
        "    <Piece NumberOfPoints=\"{}\" NumberOfVerts=\"{}\" NumberOfLines=\"{}\" \
         NumberOfStrips=\"0\" NumberOfPolys=\"0\">",
        data.points.len(),
        data.vertices.len(),
        data.lines.len()
    );
    let sections = [
        ("PointData", &data.point_data),
        ("CellData", &data.cell_data),
    ];
    for (tag, arrays) in sections {
        if arrays.is_empty() {
            continue;
        }
        let _ = writeln!(xml, "      <{tag}>");
        for array in arrays {
            write_array(&mut xml, &array.name, &array.values, encoding);
        }
        let _ = writeln!(xml, "      </{tag}>");
    }
    xml.push_str("      <Points>\n");
    write_array(
        &mut xml,
        "Points",
        &Values::Vector(data.points.clone()),
        encoding,
    );
    xml.push_str("      </Points>\n");
    let vertex_cells: Vec<Vec<usize>> = data.vertices.iter().map(|&p| vec![p]).collect();
    for (tag, cells) in [("Verts", &vertex_cells), ("Lines", &data.lines)] {
        if cells.is_empty() {
            continue;
        }
        let (connectivity, offsets) = cell_arrays(cells);
        let _ = writeln!(xml, "      <{tag}>");
        write_array(&mut xml, "connectivity", &connectivity, encoding);
        write_array(&mut xml, "offsets", &offsets, encoding);
        let _ = writeln!(xml, "      </{tag}>");
    }
    xml.push_str("    </Piece>\n  </PolyData>\n</VTKFile>\n");
    write_file(path, xml.as_bytes())
}

/// Writes a ParaView collection (`.pvd`): one data set per `(time, file)`, `file` relative to
/// the folder of `path`. Times (a time in s, a load parameter or a step number) must be finite
/// and strictly increasing, since ParaView shows only one frame per time value.
pub fn write_pvd<S: AsRef<str>>(path: &Path, entries: &[(f64, S)]) -> Result<(), OutputError> {
    let mut xml = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" \
         byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (k, (time, file)) in entries.iter().enumerate() {
        let file = file.as_ref();
        let what = format!("pvd entry {k} ({file})");
        if !time.is_finite() {
            return Err(OutputError::NonFinite {
                array: "pvd times".into(),
                index: k,
                value: *time,
            });
        }
        if k > 0 && *time <= entries[k - 1].0 {
            return Err(OutputError::invalid(
                what,
                format!(
                    "time {time} does not follow {}; times must increase (use the step \
                     number when the load parameter stands still)",
                    entries[k - 1].0
                ),
            ));
        }
        if file.is_empty() || Path::new(file).is_absolute() {
            return Err(OutputError::invalid(
                what,
                "the file name must be relative to the .pvd's folder",
            ));
        }
        let _ = writeln!(
            xml,
            "    <DataSet timestep=\"{time:e}\" group=\"\" part=\"0\" file=\"{}\"/>",
            xml_escape(file)
        );
    }
    xml.push_str("  </Collection>\n</VTKFile>\n");
    write_file(path, xml.as_bytes())
}

/// A run written as numbered frames `DIR/STEM_0000.vtp`, ... plus `DIR/STEM.pvd` listing them.
/// The `.pvd` is rewritten after every frame, so an unfinished run can already be opened.
#[derive(Debug, Clone)]
pub struct VtpSeries {
    dir: PathBuf,
    stem: String,
    encoding: Encoding,
    entries: Vec<(f64, String)>,
}

impl VtpSeries {
    pub fn new(dir: &Path, stem: &str, encoding: Encoding) -> VtpSeries {
        VtpSeries {
            dir: dir.to_path_buf(),
            stem: stem.to_string(),
            encoding,
            entries: Vec::new(),
        }
    }

    /// Writes the next frame at `time` and the updated collection; returns the frame's path.
    pub fn write_frame(&mut self, time: f64, data: &PolyData) -> Result<PathBuf, OutputError> {
        let file = format!("{}_{:04}.vtp", self.stem, self.entries.len());
        self.entries.push((time, file.clone()));
        // Check the new time before writing the frame, so a refused time leaves no stray file.
        if let Err(e) = write_pvd(&self.pvd_path(), &self.entries) {
            self.entries.pop();
            return Err(e);
        }
        let path = self.dir.join(&file);
        write_vtp(&path, data, self.encoding)?;
        Ok(path)
    }

    /// The collection file, `DIR/STEM.pvd`.
    pub fn pvd_path(&self) -> PathBuf {
        self.dir.join(format!("{}.pvd", self.stem))
    }

    /// Frames written so far.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

fn check_index(what: &str, point: usize, points: usize) -> Result<(), OutputError> {
    if point < points {
        Ok(())
    } else {
        Err(OutputError::invalid(
            what,
            format!("point index {point} is out of range (the frame has {points} points)"),
        ))
    }
}

/// Non-finite check over tuples of three; the error gives the tuple index.
pub(crate) fn check_finite_vectors(array: &str, values: &[[f64; 3]]) -> Result<(), OutputError> {
    for (index, v) in values.iter().enumerate() {
        if let Some(&value) = v.iter().find(|c| !c.is_finite()) {
            return Err(OutputError::NonFinite {
                array: array.to_string(),
                index,
                value,
            });
        }
    }
    Ok(())
}

fn check_arrays(arrays: &[DataArray], kind: &str, tuples: usize) -> Result<(), OutputError> {
    let mut names = HashSet::new();
    for array in arrays {
        let label = format!("{kind}-data array `{}`", array.name);
        if array.name.trim().is_empty() {
            return Err(OutputError::invalid(label, "an array needs a name"));
        }
        if !names.insert(array.name.as_str()) {
            return Err(OutputError::invalid(label, "the name is used twice"));
        }
        check_length(&label, array.values.len(), tuples, kind)?;
        match &array.values {
            Values::Scalar(v) => super::check_finite(&label, v)?,
            Values::Vector(v) => check_finite_vectors(&label, v)?,
            Values::Int32(_) | Values::Int64(_) => {}
        }
    }
    Ok(())
}

/// VTK's cell arrays: all point indices in a row, and the end offset of each cell.
fn cell_arrays(cells: &[Vec<usize>]) -> (Values, Values) {
    let connectivity = cells.iter().flatten().map(|&p| p as i64).collect();
    let offsets = cells
        .iter()
        .scan(0i64, |end, cell| {
            *end += cell.len() as i64;
            Some(*end)
        })
        .collect();
    (Values::Int64(connectivity), Values::Int64(offsets))
}

fn write_array(xml: &mut String, name: &str, values: &Values, encoding: Encoding) {
    let (vtk_type, components) = match values {
        Values::Scalar(_) => ("Float64", 1),
        Values::Vector(_) => ("Float64", 3),
        Values::Int32(_) => ("Int32", 1),
        Values::Int64(_) => ("Int64", 1),
    };
    let format = match encoding {
        Encoding::Ascii => "ascii",
        Encoding::Binary => "binary",
    };
    let _ = write!(
        xml,
        "        <DataArray type=\"{vtk_type}\" Name=\"{}\" NumberOfComponents=\"{components}\" \
         format=\"{format}\">\n          ",
        xml_escape(name)
    );
    match encoding {
        Encoding::Ascii => write_ascii(xml, values),
        Encoding::Binary => {
            let data = little_endian_bytes(values);
            let mut block = (data.len() as u64).to_le_bytes().to_vec();
            block.extend_from_slice(&data);
            xml.push_str(&base64(&block));
        }
    }
    xml.push_str("\n        </DataArray>\n");
}

fn write_ascii(xml: &mut String, values: &Values) {
    // `{:e}` is Rust's shortest round-trip form, so an ASCII file reads back bit for bit.
    let tokens: Vec<String> = match values {
        Values::Scalar(v) => v.iter().map(|x| format!("{x:e}")).collect(),
        Values::Vector(v) => v.iter().flatten().map(|x| format!("{x:e}")).collect(),
        Values::Int32(v) => v.iter().map(|x| x.to_string()).collect(),
        Values::Int64(v) => v.iter().map(|x| x.to_string()).collect(),
    };
    for (k, token) in tokens.iter().enumerate() {
        if k > 0 {
            xml.push_str(if k % 6 == 0 { "\n          " } else { " " });
        }
        xml.push_str(token);
    }
}

fn little_endian_bytes(values: &Values) -> Vec<u8> {
    match values {
        Values::Scalar(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
        Values::Vector(v) => v.iter().flatten().flat_map(|x| x.to_le_bytes()).collect(),
        Values::Int32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
        Values::Int64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
    }
}

/// Standard base64 (RFC 4648, with `=` padding).
fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let triple = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[(triple >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Escapes text for an XML attribute value.
pub(crate) fn xml_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            _ => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_segment_line() -> PolyData {
        PolyData {
            points: vec![[0.0, 0.0, 0.0], [1e-3, 0.0, 0.0], [2e-3, 0.0, 0.0]],
            lines: vec![vec![0, 1], vec![1, 2]],
            point_data: vec![DataArray::vector(
                "displacement",
                &[[0.0; 3], [1e-6, 0.0, 0.0], [2e-6, 0.0, 0.0]],
            )],
            cell_data: vec![
                DataArray::scalar("tension_n", &[1.5, 2.5]),
                DataArray::int32("broken", vec![0, 1]),
            ],
            ..PolyData::default()
        }
    }

    #[test]
    fn base64_matches_rfc_4648_vectors() {
        let cases = [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ];
        for (plain, encoded) in cases {
            assert_eq!(base64(plain.as_bytes()), encoded, "{plain}");
        }
        assert_eq!(base64(&[0xff, 0xfe, 0x00]), "//4A");
    }

    #[test]
    fn ascii_file_lists_cells_and_arrays() {
        let dir = std::env::temp_dir().join(format!("fibermech-vtk-ascii-{}", std::process::id()));
        let path = dir.join("frame.vtp");
        write_vtp(&path, &two_segment_line(), Encoding::Ascii).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("NumberOfPoints=\"3\" NumberOfVerts=\"0\" NumberOfLines=\"2\""));
        assert!(text.contains("Name=\"tension_n\" NumberOfComponents=\"1\" format=\"ascii\""));
        assert!(text.contains("Name=\"displacement\" NumberOfComponents=\"3\""));
        // Connectivity 0 1 1 2, end offsets 2 4.
        assert!(text.contains(
            "Name=\"connectivity\" NumberOfComponents=\"1\" format=\"ascii\">\n          0 1 1 2\n"
        ));
        assert!(text.contains(
            "Name=\"offsets\" NumberOfComponents=\"1\" format=\"ascii\">\n          2 4\n"
        ));
        assert!(text.contains("1.5e0 2.5e0"));
        assert!(!text.contains("<Verts>"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn binary_array_is_header_plus_little_endian_data() {
        let mut xml = String::new();
        write_array(
            &mut xml,
            "x",
            &Values::Scalar(vec![1.0, -2.0]),
            Encoding::Binary,
        );
        let mut expected = 16u64.to_le_bytes().to_vec();
        expected.extend_from_slice(&1.0f64.to_le_bytes());
        expected.extend_from_slice(&(-2.0f64).to_le_bytes());
        assert!(xml.contains(&base64(&expected)), "{xml}");
        assert!(xml.contains("format=\"binary\""));
    }

    #[test]
    fn wrong_tuple_count_is_refused_with_the_array_name() {
        let mut data = two_segment_line();
        data.cell_data
            .push(DataArray::scalar("damage", &[0.0, 0.1, 0.2]));
        let err = data.validate().unwrap_err();
        assert!(matches!(
            &err,
            OutputError::Length {
                found: 3,
                expected: 2,
                ..
            }
        ));
        assert!(err.to_string().contains("`damage`"), "{err}");

        let mut data = two_segment_line();
        data.point_data
            .push(DataArray::int64("fiber_id", vec![0, 0]));
        let err = data.validate().unwrap_err();
        assert!(
            err.to_string()
                .contains("`fiber_id` has 2 entries, expected 3 (one per point)"),
            "{err}"
        );
    }

    #[test]
    fn nan_and_infinity_are_refused_and_nothing_is_written() {
        let dir = std::env::temp_dir().join(format!("fibermech-vtk-nan-{}", std::process::id()));
        let path = dir.join("frame.vtp");
        let mut data = two_segment_line();
        data.cell_data[0] = DataArray::scalar("tension_n", &[1.0, f64::NAN]);
        let err = write_vtp(&path, &data, Encoding::Binary).unwrap_err();
        assert!(
            matches!(&err, OutputError::NonFinite { index: 1, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("`tension_n`"), "{err}");
        assert!(!path.exists());

        let mut data = two_segment_line();
        data.points[2][1] = f64::INFINITY;
        let err = write_vtp(&path, &data, Encoding::Ascii).unwrap_err();
        assert!(err.to_string().starts_with("points: entry 2"), "{err}");
        let mut data = two_segment_line();
        data.point_data[0] =
            DataArray::vector("displacement", &[[0.0; 3], [0.0, f64::NAN, 0.0], [0.0; 3]]);
        assert!(matches!(
            write_vtp(&path, &data, Encoding::Ascii),
            Err(OutputError::NonFinite { index: 1, .. })
        ));
        assert!(!path.exists());
    }

    #[test]
    fn bad_cells_and_names_are_refused() {
        let mut data = two_segment_line();
        data.lines.push(vec![2, 3]);
        data.cell_data.clear();
        let err = data.validate().unwrap_err();
        assert!(err.to_string().contains("line cell 2"), "{err}");

        let mut data = two_segment_line();
        data.lines[1] = vec![2];
        assert!(data
            .validate()
            .unwrap_err()
            .to_string()
            .contains("at least 2"));

        let mut data = two_segment_line();
        data.vertices.push(7);
        assert!(data
            .validate()
            .unwrap_err()
            .to_string()
            .contains("vertex cell 0"));

        let mut data = two_segment_line();
        data.cell_data
            .push(DataArray::scalar("tension_n", &[0.0, 0.0]));
        assert!(data
            .validate()
            .unwrap_err()
            .to_string()
            .contains("used twice"));
    }

    #[test]
    fn vertices_come_before_lines_in_the_cell_count() {
        let mut data = two_segment_line();
        data.vertices = vec![0, 2];
        assert_eq!(data.cell_count(), 4);
        // The two line-cell arrays now have too few tuples.
        assert!(matches!(
            data.validate(),
            Err(OutputError::Length { expected: 4, .. })
        ));
    }

    #[test]
    fn pvd_lists_frames_and_refuses_unordered_times() {
        let dir = std::env::temp_dir().join(format!("fibermech-pvd-{}", std::process::id()));
        let path = dir.join("run.pvd");
        write_pvd(&path, &[(0.0, "a_0000.vtp"), (0.5, "a&b.vtp")]).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.contains("<DataSet timestep=\"0e0\" group=\"\" part=\"0\" file=\"a_0000.vtp\"/>")
        );
        assert!(text.contains("timestep=\"5e-1\""));
        assert!(text.contains("file=\"a&amp;b.vtp\""));
        let err = write_pvd(&path, &[(1.0, "a.vtp"), (1.0, "b.vtp")]).unwrap_err();
        assert!(err.to_string().contains("times must increase"), "{err}");
        assert!(write_pvd(&path, &[(f64::NAN, "a.vtp")]).is_err());
        assert!(write_pvd(&path, &[(0.0, "/abs/a.vtp")]).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn series_writes_numbered_frames_and_keeps_the_collection_current() {
        let dir = std::env::temp_dir().join(format!("fibermech-series-{}", std::process::id()));
        let mut series = VtpSeries::new(&dir, "line", Encoding::Binary);
        let first = series.write_frame(0.0, &two_segment_line()).unwrap();
        assert_eq!(first, dir.join("line_0000.vtp"));
        series.write_frame(1.0, &two_segment_line()).unwrap();
        assert!(series.write_frame(1.0, &two_segment_line()).is_err());
        assert_eq!(series.len(), 2);
        assert!(!dir.join("line_0002.vtp").exists());
        let pvd = std::fs::read_to_string(series.pvd_path()).unwrap();
        assert!(pvd.contains("line_0000.vtp") && pvd.contains("line_0001.vtp"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
