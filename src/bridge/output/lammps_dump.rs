//! LAMMPS text dumps, read by OVITO (and by LAMMPS's own `read_dump`/`rerun`): an atoms file in
//! the layout of `dump custom` and a bonds file in the layout of `dump local`. Each `append`
//! writes one frame at the end of the file and flushes it, so a run grows a multi-frame dump
//! that can be opened while it runs.
//!
//! Atoms frame (`AtomDump`):
//! ```text
//! ITEM: TIMESTEP
//! 10
//! ITEM: NUMBER OF ATOMS
//! 2
//! ITEM: BOX BOUNDS ss ss ss
//! xlo xhi
//! ylo yhi
//! zlo zhi
//! ITEM: ATOMS id type x y z radius vx vy vz [extra columns]
//! 1 1 0e0 0e0 0e0 5e-4 0e0 0e0 0e0
//! ...
//! ```
//! Bonds frame (`BondDump`): `ITEM: TIMESTEP`, `ITEM: NUMBER OF ENTRIES`, `ITEM: BOX BOUNDS`,
//! then `ITEM: ENTRIES batom1 batom2 bond_force_n broken [extra columns]`, one bond a line, the
//! two ends given by the atom ids of the atoms file. `ss` marks non-periodic, shrink-wrapped
//! bounds, as in the decks `export-lammps` writes (`boundary s s s`). Numbers are in SI units
//! and in Rust's shortest round-trip form.

use super::vtk::check_finite_vectors;
use super::{check_finite, check_length, OutputError};
use std::fmt::Write as _;
use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The fixed columns of an atoms frame; extra columns follow.
pub const ATOM_COLUMNS: [&str; 9] = ["id", "type", "x", "y", "z", "radius", "vx", "vy", "vz"];

/// The fixed columns of a bonds frame; extra columns follow.
pub const BOND_COLUMNS: [&str; 4] = ["batom1", "batom2", "bond_force_n", "broken"];

/// Lower and upper bound of the box along x, y and z, m.
pub type BoxBounds = [[f64; 2]; 3];

/// An extra named column: one value per atom (or per bond).
pub type Column<'a> = (&'a str, &'a [f64]);

/// The smallest box holding every sphere whole (centre ± radius), m.
pub fn bounding_box(positions: &[[f64; 3]], radius: &[f64]) -> BoxBounds {
    let mut bounds = [[f64::INFINITY, f64::NEG_INFINITY]; 3];
    for (k, x) in positions.iter().enumerate() {
        let r = radius.get(k).copied().unwrap_or(0.0);
        for c in 0..3 {
            bounds[c][0] = bounds[c][0].min(x[c] - r);
            bounds[c][1] = bounds[c][1].max(x[c] + r);
        }
    }
    if positions.is_empty() {
        bounds = [[0.0, 0.0]; 3];
    }
    bounds
}

/// One frame of the atoms dump.
#[derive(Debug, Clone, Copy)]
pub struct AtomFrame<'a> {
    /// Step number (LAMMPS's timestep); must increase from frame to frame.
    pub timestep: u64,
    pub box_bounds: BoxBounds,
    /// Atom ids; `None` numbers the atoms 1, 2, … in order. Give the tags of an exported
    /// LAMMPS data file here to compare with a LAMMPS run atom by atom.
    pub ids: Option<&'a [u64]>,
    /// Atom types (≥ 1), e.g. fiber index + 1 so OVITO colours each fiber.
    pub types: &'a [u32],
    /// Positions, m.
    pub positions: &'a [[f64; 3]],
    /// Radii, m.
    pub radius: &'a [f64],
    /// Velocities, m/s.
    pub velocity: &'a [[f64; 3]],
    /// More columns after `vx vy vz`, e.g. `("temperature", &t)`.
    pub extra: &'a [Column<'a>],
}

/// One frame of the bonds dump.
#[derive(Debug, Clone, Copy)]
pub struct BondFrame<'a> {
    pub timestep: u64,
    pub box_bounds: BoxBounds,
    /// Atom ids of the two ends of each bond (the ids of the atoms dump).
    pub atoms: &'a [[u64; 2]],
    /// Bond force, N (tension positive).
    pub force_n: &'a [f64],
    /// Broken bonds are listed with `broken` = 1.
    pub broken: &'a [bool],
    /// More columns after `broken`.
    pub extra: &'a [Column<'a>],
}

/// A multi-frame atoms dump (`dump custom` layout).
#[derive(Debug)]
pub struct AtomDump {
    file: FrameFile,
}

impl AtomDump {
    /// Creates (or empties) the file.
    pub fn create(path: &Path) -> Result<AtomDump, OutputError> {
        Ok(AtomDump {
            file: FrameFile::create(path)?,
        })
    }

    /// Appends one frame; nothing is written if the frame is invalid.
    pub fn append(&mut self, frame: &AtomFrame) -> Result<(), OutputError> {
        let n = frame.positions.len();
        if let Some(ids) = frame.ids {
            check_length("ids", ids.len(), n, "atom")?;
            check_ids(ids)?;
        }
        check_length("types", frame.types.len(), n, "atom")?;
        check_length("radius", frame.radius.len(), n, "atom")?;
        check_length("velocity", frame.velocity.len(), n, "atom")?;
        if let Some(k) = frame.types.iter().position(|&t| t == 0) {
            return Err(OutputError::invalid(
                "types",
                format!("entry {k} is 0; LAMMPS atom types start at 1"),
            ));
        }
        check_finite_vectors("positions", frame.positions)?;
        check_finite("radius", frame.radius)?;
        check_finite_vectors("velocity", frame.velocity)?;
        check_columns(frame.extra, n, "atom", &ATOM_COLUMNS)?;
        check_bounds(&frame.box_bounds)?;

        let mut text = String::new();
        let header: Vec<&str> = ATOM_COLUMNS
            .into_iter()
            .chain(frame.extra.iter().map(|c| c.0))
            .collect();
        frame_header(
            &mut text,
            frame.timestep,
            "NUMBER OF ATOMS",
            n,
            &frame.box_bounds,
        );
        let _ = writeln!(text, "ITEM: ATOMS {}", header.join(" "));
        for i in 0..n {
            let id = frame.ids.map_or(i as u64 + 1, |ids| ids[i]);
            let [x, y, z] = frame.positions[i];
            let [vx, vy, vz] = frame.velocity[i];
            let _ = write!(
                text,
                "{id} {} {x:e} {y:e} {z:e} {:e} {vx:e} {vy:e} {vz:e}",
                frame.types[i], frame.radius[i]
            );
            for (_, values) in frame.extra {
                let _ = write!(text, " {:e}", values[i]);
            }
            text.push('\n');
        }
        self.file.append(frame.timestep, &text)
    }

    pub fn path(&self) -> &Path {
        &self.file.path
    }
}

/// A multi-frame bonds dump (`dump local` layout).
#[derive(Debug)]
pub struct BondDump {
    file: FrameFile,
}

impl BondDump {
    /// Creates (or empties) the file.
    pub fn create(path: &Path) -> Result<BondDump, OutputError> {
        Ok(BondDump {
            file: FrameFile::create(path)?,
        })
    }

    /// Appends one frame; nothing is written if the frame is invalid.
    pub fn append(&mut self, frame: &BondFrame) -> Result<(), OutputError> {
        let n = frame.atoms.len();
        check_length("bond_force_n", frame.force_n.len(), n, "bond")?;
        check_length("broken", frame.broken.len(), n, "bond")?;
        check_finite("bond_force_n", frame.force_n)?;
        check_columns(frame.extra, n, "bond", &BOND_COLUMNS)?;
        check_bounds(&frame.box_bounds)?;
        if let Some(k) = frame.atoms.iter().position(|b| b[0] == 0 || b[1] == 0) {
            return Err(OutputError::invalid(
                format!("bond {k}"),
                "atom id 0; LAMMPS atom ids start at 1",
            ));
        }

        let mut text = String::new();
        frame_header(
            &mut text,
            frame.timestep,
            "NUMBER OF ENTRIES",
            n,
            &frame.box_bounds,
        );
        let header: Vec<&str> = BOND_COLUMNS
            .into_iter()
            .chain(frame.extra.iter().map(|c| c.0))
            .collect();
        let _ = writeln!(text, "ITEM: ENTRIES {}", header.join(" "));
        for k in 0..n {
            let [a, b] = frame.atoms[k];
            let _ = write!(
                text,
                "{a} {b} {:e} {}",
                frame.force_n[k],
                u8::from(frame.broken[k])
            );
            for (_, values) in frame.extra {
                let _ = write!(text, " {:e}", values[k]);
            }
            text.push('\n');
        }
        self.file.append(frame.timestep, &text)
    }

    pub fn path(&self) -> &Path {
        &self.file.path
    }
}

/// The file both dumps append to, with the timestep order check they share.
#[derive(Debug)]
struct FrameFile {
    path: PathBuf,
    file: File,
    last_timestep: Option<u64>,
}

impl FrameFile {
    fn create(path: &Path) -> Result<FrameFile, OutputError> {
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).map_err(|e| OutputError::io(parent, e))?;
        }
        let file = File::create(path).map_err(|e| OutputError::io(path, e))?;
        Ok(FrameFile {
            path: path.to_path_buf(),
            file,
            last_timestep: None,
        })
    }

    fn append(&mut self, timestep: u64, text: &str) -> Result<(), OutputError> {
        if let Some(last) = self.last_timestep.filter(|&last| timestep <= last) {
            return Err(OutputError::invalid(
                "timestep",
                format!("{timestep} does not follow {last}; frames must be in increasing order"),
            ));
        }
        self.file
            .write_all(text.as_bytes())
            .and_then(|_| self.file.flush())
            .map_err(|e| OutputError::io(&self.path, e))?;
        self.last_timestep = Some(timestep);
        Ok(())
    }
}

/// The lines every frame starts with; `count_item` is `NUMBER OF ATOMS` or `NUMBER OF ENTRIES`.
fn frame_header(text: &mut String, timestep: u64, count_item: &str, n: usize, bounds: &BoxBounds) {
    let _ = writeln!(text, "ITEM: TIMESTEP\n{timestep}\nITEM: {count_item}\n{n}");
    let _ = writeln!(text, "ITEM: BOX BOUNDS ss ss ss");
    for [lo, hi] in bounds {
        let _ = writeln!(text, "{lo:e} {hi:e}");
    }
}

fn check_ids(ids: &[u64]) -> Result<(), OutputError> {
    let mut seen = std::collections::HashSet::new();
    for (k, &id) in ids.iter().enumerate() {
        if id == 0 {
            return Err(OutputError::invalid(
                "ids",
                format!("entry {k} is 0; LAMMPS atom ids start at 1"),
            ));
        }
        if !seen.insert(id) {
            return Err(OutputError::invalid(
                "ids",
                format!("id {id} is used twice"),
            ));
        }
    }
    Ok(())
}

fn check_columns(
    columns: &[Column],
    n: usize,
    per: &str,
    reserved: &[&str],
) -> Result<(), OutputError> {
    let mut seen = std::collections::HashSet::new();
    for (name, values) in columns {
        let label = format!("column `{name}`");
        if name.is_empty() || name.chars().any(char::is_whitespace) {
            return Err(OutputError::invalid(
                label,
                "a column name must be one word (no spaces)",
            ));
        }
        if reserved.contains(name) || !seen.insert(*name) {
            return Err(OutputError::invalid(label, "the name is already a column"));
        }
        check_length(&label, values.len(), n, per)?;
        check_finite(&label, *values)?;
    }
    Ok(())
}

fn check_bounds(bounds: &BoxBounds) -> Result<(), OutputError> {
    for (c, [lo, hi]) in bounds.iter().enumerate() {
        let axis = ["x", "y", "z"][c];
        check_finite(&format!("box bounds {axis}"), [lo, hi])?;
        if lo > hi {
            return Err(OutputError::invalid(
                format!("box bounds {axis}"),
                format!("lower bound {lo} is above upper bound {hi}"),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> PathBuf {
        std::env::temp_dir()
            .join(format!("fibermech-dump-{}", std::process::id()))
            .join(name)
    }

    #[test]
    fn atom_frames_follow_the_dump_custom_layout() {
        let path = temp("atoms.dump");
        let positions = [[0.0, 0.0, 0.0], [1e-3, 0.0, 0.0]];
        let radius = [5e-4, 5e-4];
        let velocity = [[0.0; 3], [1.5, 0.0, -2.0]];
        let temperature = [300.0, 301.0];
        let mut dump = AtomDump::create(&path).unwrap();
        let frame = AtomFrame {
            timestep: 0,
            box_bounds: bounding_box(&positions, &radius),
            ids: None,
            types: &[1, 2],
            positions: &positions,
            radius: &radius,
            velocity: &velocity,
            extra: &[("temperature", &temperature)],
        };
        dump.append(&frame).unwrap();
        dump.append(&AtomFrame {
            timestep: 10,
            ids: Some(&[2, 1]),
            ..frame
        })
        .unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2 * 11);
        assert_eq!(
            lines[..11],
            [
                "ITEM: TIMESTEP",
                "0",
                "ITEM: NUMBER OF ATOMS",
                "2",
                "ITEM: BOX BOUNDS ss ss ss",
                "-5e-4 1.5e-3",
                "-5e-4 5e-4",
                "-5e-4 5e-4",
                "ITEM: ATOMS id type x y z radius vx vy vz temperature",
                "1 1 0e0 0e0 0e0 5e-4 0e0 0e0 0e0 3e2",
                "2 2 1e-3 0e0 0e0 5e-4 1.5e0 0e0 -2e0 3.01e2",
            ]
        );
        assert_eq!(lines[11..13], ["ITEM: TIMESTEP", "10"]);
        assert!(lines[20].starts_with("2 1 0e0"));
        // Frames go forward only.
        let err = dump.append(&frame).unwrap_err();
        assert!(err.to_string().contains("increasing order"), "{err}");
        std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
    }

    #[test]
    fn bad_atom_frames_are_refused_before_anything_is_written() {
        let path = temp("bad_atoms.dump");
        let mut dump = AtomDump::create(&path).unwrap();
        let positions = [[0.0; 3], [1.0, 0.0, 0.0]];
        let velocity = [[0.0; 3]; 2];
        let frame = AtomFrame {
            timestep: 0,
            box_bounds: [[0.0, 1.0]; 3],
            ids: None,
            types: &[1, 1],
            positions: &positions,
            radius: &[0.1, 0.1],
            velocity: &velocity,
            extra: &[],
        };
        let nan_r = [0.1, f64::NAN];
        let short: [Column; 1] = [("t", &[1.0])];
        let reserved: [Column; 1] = [("x", &[1.0, 2.0])];
        let spaced: [Column; 1] = [("a b", &[1.0, 2.0])];
        let bad: Vec<(AtomFrame, &str)> = vec![
            (
                AtomFrame {
                    radius: &nan_r,
                    ..frame
                },
                "radius: entry 1 is NaN",
            ),
            (
                AtomFrame {
                    types: &[1, 0],
                    ..frame
                },
                "atom types start at 1",
            ),
            (
                AtomFrame {
                    ids: Some(&[3, 3]),
                    ..frame
                },
                "id 3 is used twice",
            ),
            (
                AtomFrame {
                    extra: &short,
                    ..frame
                },
                "column `t` has 1 entries, expected 2 (one per atom)",
            ),
            (
                AtomFrame {
                    extra: &reserved,
                    ..frame
                },
                "already a column",
            ),
            (
                AtomFrame {
                    extra: &spaced,
                    ..frame
                },
                "one word",
            ),
            (
                AtomFrame {
                    box_bounds: [[1.0, 0.0]; 3],
                    ..frame
                },
                "lower bound 1 is above",
            ),
        ];
        for (frame, message) in bad {
            let err = dump.append(&frame).unwrap_err().to_string();
            assert!(err.contains(message), "{err} should contain {message}");
        }
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "");
        std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
    }

    #[test]
    fn bond_frames_follow_the_dump_local_layout() {
        let path = temp("bonds.dump");
        let mut dump = BondDump::create(&path).unwrap();
        let frame = BondFrame {
            timestep: 5,
            box_bounds: [[0.0, 1.0]; 3],
            atoms: &[[1, 2], [2, 3]],
            force_n: &[0.25, 0.0],
            broken: &[false, true],
            extra: &[],
        };
        dump.append(&frame).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[..4],
            ["ITEM: TIMESTEP", "5", "ITEM: NUMBER OF ENTRIES", "2"]
        );
        assert_eq!(lines[8], "ITEM: ENTRIES batom1 batom2 bond_force_n broken");
        assert_eq!(lines[9..], ["1 2 2.5e-1 0", "2 3 0e0 1"]);
        let err = dump
            .append(&BondFrame {
                timestep: 6,
                force_n: &[f64::INFINITY, 0.0],
                ..frame
            })
            .unwrap_err();
        assert!(
            err.to_string().contains("bond_force_n: entry 0 is inf"),
            "{err}"
        );
        let err = dump
            .append(&BondFrame {
                timestep: 6,
                atoms: &[[0, 2], [2, 3]],
                ..frame
            })
            .unwrap_err();
        assert!(err.to_string().contains("bond 0"), "{err}");
        std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
    }

    #[test]
    fn bounding_box_holds_whole_spheres() {
        let b = bounding_box(&[[0.0, 1.0, 2.0], [1.0, -1.0, 2.0]], &[0.5, 0.25]);
        assert_eq!(b, [[-0.5, 1.25], [-1.25, 1.5], [1.5, 2.5]]);
        assert_eq!(bounding_box(&[], &[]), [[0.0, 0.0]; 3]);
    }
}
