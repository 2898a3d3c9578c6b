//! Ready-made PolyData frames for the three kinds of run, built from plain slices (no model
//! types): a line-model frame, a file of contact points, and a particle frame (spheres and
//! bonds). Array names carry their SI unit where they have one.

use super::vtk::{check_finite_vectors, DataArray, PolyData};
use super::{check_finite, check_length, OutputError};

/// One state of a line (beam) run. Nodes and segments are numbered across all fibers, as in the
/// line model; each segment becomes a two-point line cell, so the per-segment values are cell
/// data, and the segments of one fiber share their nodes (a fiber is a connected polyline).
#[derive(Debug, Clone, Copy)]
pub struct LineFrame<'a> {
    /// Current node positions, m.
    pub positions: &'a [[f64; 3]],
    /// Node displacement from the reference configuration, m.
    pub displacement: &'a [[f64; 3]],
    /// Force on each node (internal force, or reaction at a support), N.
    pub nodal_force: &'a [[f64; 3]],
    /// The two node indices of each segment.
    pub segments: &'a [[usize; 2]],
    /// Per segment: axial strain ε = |e|/l₀ − 1.
    pub axial_strain: &'a [f64],
    /// Per segment: axial force E A ε, N.
    pub tension_n: &'a [f64],
    /// Per segment: bending moment magnitude, N·m (e.g. the mean of its two joints).
    pub bending_moment_nm: &'a [f64],
    /// Per segment: twisting moment, N·m.
    pub twist_moment_nm: &'a [f64],
    /// Per segment: damage D ∈ [0, 1] (0 when the run has no failure law).
    pub damage: &'a [f64],
    /// Per segment: broken or not.
    pub broken: &'a [bool],
    /// Per segment: index of its fiber.
    pub fiber_id: &'a [usize],
    /// Per segment: index of its yarn (a weave), `None` otherwise.
    pub yarn_id: Option<&'a [usize]>,
}

/// The PolyData of a line frame: point data `displacement`, `nodal_force`; cell data
/// `axial_strain`, `tension_n`, `bending_moment_nm`, `twist_moment_nm`, `damage`, `broken`
/// (Int32 0/1), `fiber_id` (Int32) and, for a weave, `yarn_id` (Int32).
pub fn line_frame(frame: &LineFrame) -> Result<PolyData, OutputError> {
    let nodes = frame.positions.len();
    check_length("displacement", frame.displacement.len(), nodes, "node")?;
    check_length("nodal_force", frame.nodal_force.len(), nodes, "node")?;
    let segments = frame.segments.len();
    let per_segment = [
        ("axial_strain", frame.axial_strain),
        ("tension_n", frame.tension_n),
        ("bending_moment_nm", frame.bending_moment_nm),
        ("twist_moment_nm", frame.twist_moment_nm),
        ("damage", frame.damage),
    ];
    for (name, values) in per_segment {
        check_length(name, values.len(), segments, "segment")?;
    }
    check_length("broken", frame.broken.len(), segments, "segment")?;
    check_length("fiber_id", frame.fiber_id.len(), segments, "segment")?;
    let mut cell_data: Vec<DataArray> = per_segment
        .iter()
        .map(|(name, values)| DataArray::scalar(name, values))
        .collect();
    cell_data.push(DataArray::int32("broken", flags(frame.broken)));
    cell_data.push(DataArray::int32(
        "fiber_id",
        small_ints("fiber_id", frame.fiber_id)?,
    ));
    if let Some(yarns) = frame.yarn_id {
        check_length("yarn_id", yarns.len(), segments, "segment")?;
        cell_data.push(DataArray::int32("yarn_id", small_ints("yarn_id", yarns)?));
    }
    let data = PolyData {
        points: frame.positions.to_vec(),
        vertices: Vec::new(),
        lines: frame.segments.iter().map(|s| s.to_vec()).collect(),
        point_data: vec![
            DataArray::vector("displacement", frame.displacement),
            DataArray::vector("nodal_force", frame.nodal_force),
        ],
        cell_data,
    };
    data.validate()?;
    Ok(data)
}

/// Contact points as vertex cells: point data `normal_force_n` (N) and `slip_state` (Int32:
/// 0 stick, 1 slip).
pub fn contact_points(
    points: &[[f64; 3]],
    normal_force_n: &[f64],
    slipping: &[bool],
) -> Result<PolyData, OutputError> {
    check_length(
        "normal_force_n",
        normal_force_n.len(),
        points.len(),
        "contact point",
    )?;
    check_length("slip_state", slipping.len(), points.len(), "contact point")?;
    let data = PolyData {
        points: points.to_vec(),
        vertices: (0..points.len()).collect(),
        lines: Vec::new(),
        point_data: vec![
            DataArray::scalar("normal_force_n", normal_force_n),
            DataArray::int32("slip_state", flags(slipping)),
        ],
        cell_data: Vec::new(),
    };
    data.validate()?;
    Ok(data)
}

/// One state of a particle run. Optional fields are left out of the file when `None` (a
/// conductivity run has temperatures but no velocities; a mechanical run the reverse).
#[derive(Debug, Clone, Copy)]
pub struct ParticleFrame<'a> {
    /// Sphere centres, m.
    pub positions: &'a [[f64; 3]],
    /// Sphere radii, m.
    pub radius: &'a [f64],
    /// Per sphere: index of its fiber.
    pub fiber_id: &'a [usize],
    /// Per sphere: index of its yarn (a weave), `None` otherwise.
    pub yarn_id: Option<&'a [usize]>,
    /// Velocities, m/s.
    pub velocity: Option<&'a [[f64; 3]]>,
    /// Angular velocities, rad/s.
    pub angular_velocity: Option<&'a [[f64; 3]]>,
    /// Temperatures, K.
    pub temperature: Option<&'a [f64]>,
    /// The two sphere indices of each bond.
    pub bonds: &'a [[usize; 2]],
    /// Per bond: axial force, N (tension positive).
    pub bond_force_n: &'a [f64],
    /// Per bond: broken or not.
    pub bond_broken: &'a [bool],
}

/// A particle frame as two PolyData on the same points: `spheres` (one vertex cell per sphere;
/// point data `radius`, `fiber_id`, `bond_count` = intact bonds of the sphere, and
/// `yarn_id`, `velocity`, `angular_velocity`, `temperature` when given) and `bonds` (one line cell per
/// bond; cell data `bond_force_n`, `broken`). They are two files because VTK wants every cell
/// array defined on every cell, and bond values mean nothing on a sphere.
#[derive(Debug, Clone, PartialEq)]
pub struct ParticleFrameData {
    pub spheres: PolyData,
    pub bonds: PolyData,
}

pub fn particle_frame(frame: &ParticleFrame) -> Result<ParticleFrameData, OutputError> {
    let n = frame.positions.len();
    check_length("radius", frame.radius.len(), n, "sphere")?;
    check_length("fiber_id", frame.fiber_id.len(), n, "sphere")?;
    let bonds = frame.bonds.len();
    check_length("bond_force_n", frame.bond_force_n.len(), bonds, "bond")?;
    check_length("broken", frame.bond_broken.len(), bonds, "bond")?;
    check_finite_vectors("positions", frame.positions)?;
    check_finite("bond_force_n", frame.bond_force_n)?;
    let mut bond_count = vec![0i32; n];
    for (k, (pair, &broken)) in frame.bonds.iter().zip(frame.bond_broken).enumerate() {
        for &i in pair {
            if i >= n {
                return Err(OutputError::invalid(
                    format!("bond {k}"),
                    format!("sphere index {i} is out of range (the frame has {n} spheres)"),
                ));
            }
            if !broken {
                bond_count[i] += 1;
            }
        }
    }
    let mut point_data = vec![
        DataArray::scalar("radius", frame.radius),
        DataArray::int32("fiber_id", small_ints("fiber_id", frame.fiber_id)?),
        DataArray::int32("bond_count", bond_count),
    ];
    if let Some(yarns) = frame.yarn_id {
        check_length("yarn_id", yarns.len(), n, "sphere")?;
        point_data.push(DataArray::int32("yarn_id", small_ints("yarn_id", yarns)?));
    }
    if let Some(v) = frame.velocity {
        point_data.push(DataArray::vector("velocity", v));
    }
    if let Some(w) = frame.angular_velocity {
        point_data.push(DataArray::vector("angular_velocity", w));
    }
    if let Some(t) = frame.temperature {
        point_data.push(DataArray::scalar("temperature", t));
    }
    let spheres = PolyData {
        points: frame.positions.to_vec(),
        vertices: (0..n).collect(),
        lines: Vec::new(),
        point_data,
        cell_data: Vec::new(),
    };
    let bonds = PolyData {
        points: frame.positions.to_vec(),
        vertices: Vec::new(),
        lines: frame.bonds.iter().map(|b| b.to_vec()).collect(),
        point_data: Vec::new(),
        cell_data: vec![
            DataArray::scalar("bond_force_n", frame.bond_force_n),
            DataArray::int32("broken", flags(frame.bond_broken)),
        ],
    };
    spheres.validate()?;
    bonds.validate()?;
    Ok(ParticleFrameData { spheres, bonds })
}

fn flags(values: &[bool]) -> Vec<i32> {
    values.iter().map(|&b| i32::from(b)).collect()
}

/// Indices as Int32 (what ParaView colours by most readily); refuses ones that do not fit.
/// The fiber geometry as PolyData: one polyline cell per fiber, cell data `fiber_id`, `radius_m`
/// and, when given (a weave), `yarn_id` (Int32).
pub fn geometry_frame(
    set: &crate::bridge::geometry::FiberSet,
    yarn_of_fiber: Option<&[usize]>,
) -> Result<PolyData, OutputError> {
    let mut points = Vec::with_capacity(set.point_count());
    let mut lines = Vec::with_capacity(set.fibers.len());
    for f in &set.fibers {
        let start = points.len();
        points.extend_from_slice(&f.points);
        lines.push((start..points.len()).collect());
    }
    let ids: Vec<usize> = (0..set.fibers.len()).collect();
    let radii: Vec<f64> = set.fibers.iter().map(|f| f.radius).collect();
    let mut cell_data = vec![
        DataArray::int32("fiber_id", small_ints("fiber_id", &ids)?),
        DataArray::scalar("radius_m", &radii),
    ];
    if let Some(yarns) = yarn_of_fiber {
        check_length("yarn_id", yarns.len(), set.fibers.len(), "fiber")?;
        cell_data.push(DataArray::int32("yarn_id", small_ints("yarn_id", yarns)?));
    }
    let data = PolyData {
        points,
        vertices: Vec::new(),
        lines,
        point_data: Vec::new(),
        cell_data,
    };
    data.validate()?;
    Ok(data)
}

fn small_ints(array: &str, values: &[usize]) -> Result<Vec<i32>, OutputError> {
    values
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            i32::try_from(v).map_err(|_| {
                OutputError::invalid(array, format!("entry {k} ({v}) does not fit an Int32"))
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bridge::output::vtk::Values;

    /// Two fibers of two and one segments.
    fn frame_arrays() -> (Vec<[f64; 3]>, Vec<[usize; 2]>) {
        let positions = vec![
            [0.0, 0.0, 0.0],
            [1e-3, 0.0, 0.0],
            [2e-3, 0.0, 0.0],
            [0.0, 1e-3, 0.0],
            [1e-3, 1e-3, 0.0],
        ];
        (positions, vec![[0, 1], [1, 2], [3, 4]])
    }

    #[test]
    fn line_frame_has_one_cell_per_segment_and_every_named_array() {
        let (positions, segments) = frame_arrays();
        let zeros3 = vec![[0.0; 3]; 5];
        let per_segment = [0.01, 0.02, 0.03];
        let frame = LineFrame {
            positions: &positions,
            displacement: &zeros3,
            nodal_force: &zeros3,
            segments: &segments,
            axial_strain: &per_segment,
            tension_n: &[10.0, 20.0, 30.0],
            bending_moment_nm: &per_segment,
            twist_moment_nm: &per_segment,
            damage: &[0.0, 0.5, 1.0],
            broken: &[false, false, true],
            fiber_id: &[0, 0, 1],
            yarn_id: Some(&[4, 4, 7]),
        };
        let data = line_frame(&frame).unwrap();
        assert_eq!(data.lines, vec![vec![0, 1], vec![1, 2], vec![3, 4]]);
        let names: Vec<&str> = data.cell_data.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "axial_strain",
                "tension_n",
                "bending_moment_nm",
                "twist_moment_nm",
                "damage",
                "broken",
                "fiber_id",
                "yarn_id"
            ]
        );
        assert_eq!(data.cell_data[5].values, Values::Int32(vec![0, 0, 1]));
        assert_eq!(data.cell_data[6].values, Values::Int32(vec![0, 0, 1]));
        assert_eq!(data.cell_data[7].values, Values::Int32(vec![4, 4, 7]));
        let err = line_frame(&LineFrame {
            yarn_id: Some(&[4, 4]),
            ..frame
        })
        .unwrap_err();
        assert_eq!(
            err.to_string(),
            "yarn_id has 2 entries, expected 3 (one per segment)"
        );
        assert_eq!(data.point_data[0].name, "displacement");

        let short = LineFrame {
            tension_n: &[10.0, 20.0],
            ..frame
        };
        let err = line_frame(&short).unwrap_err().to_string();
        assert_eq!(err, "tension_n has 2 entries, expected 3 (one per segment)");
        let bad_node = [[0, 1], [1, 2], [3, 5]];
        let err = line_frame(&LineFrame {
            segments: &bad_node,
            ..frame
        })
        .unwrap_err();
        assert!(err.to_string().contains("line cell 2"), "{err}");
        let nan = [0.0, f64::NAN, 0.0];
        let err = line_frame(&LineFrame {
            damage: &nan,
            ..frame
        })
        .unwrap_err();
        assert!(
            err.to_string().contains("`damage`: entry 1 is NaN"),
            "{err}"
        );
    }

    #[test]
    fn contact_points_are_vertices_with_slip_state() {
        let points = [[0.0; 3], [1.0, 0.0, 0.0]];
        let data = contact_points(&points, &[0.5, 0.25], &[false, true]).unwrap();
        assert_eq!(data.vertices, vec![0, 1]);
        assert_eq!(data.point_data[1].values, Values::Int32(vec![0, 1]));
        assert!(contact_points(&points, &[0.5], &[false, true]).is_err());
        assert!(contact_points(&points, &[0.5, f64::INFINITY], &[false, true]).is_err());
    }

    #[test]
    fn particle_frame_counts_intact_bonds_and_leaves_out_missing_fields() {
        let positions = [[0.0; 3], [1e-3, 0.0, 0.0], [2e-3, 0.0, 0.0]];
        let frame = ParticleFrame {
            positions: &positions,
            radius: &[5e-4; 3],
            fiber_id: &[0, 0, 0],
            yarn_id: None,
            velocity: None,
            angular_velocity: None,
            temperature: Some(&[300.0, 310.0, 320.0]),
            bonds: &[[0, 1], [1, 2]],
            bond_force_n: &[1.0, 0.0],
            bond_broken: &[false, true],
        };
        let data = particle_frame(&frame).unwrap();
        let names: Vec<&str> = data
            .spheres
            .point_data
            .iter()
            .map(|a| a.name.as_str())
            .collect();
        assert_eq!(names, ["radius", "fiber_id", "bond_count", "temperature"]);
        assert_eq!(
            data.spheres.point_data[2].values,
            Values::Int32(vec![1, 1, 0])
        );
        assert_eq!(data.spheres.vertices, vec![0, 1, 2]);
        assert_eq!(data.bonds.lines, vec![vec![0, 1], vec![1, 2]]);
        assert_eq!(data.bonds.cell_data[1].values, Values::Int32(vec![0, 1]));

        let velocity = [[0.0; 3]; 2];
        let err = particle_frame(&ParticleFrame {
            velocity: Some(&velocity),
            ..frame
        })
        .unwrap_err();
        assert!(
            err.to_string().contains("`velocity` has 2 entries"),
            "{err}"
        );
        let err = particle_frame(&ParticleFrame {
            bonds: &[[0, 1], [1, 3]],
            ..frame
        })
        .unwrap_err();
        assert!(
            err.to_string().starts_with("bond 1: sphere index 3"),
            "{err}"
        );
    }
}
