//! The fields of a run for ParaView (`groan run --fields vtu`): a sink of the run's fields
//! frames ([`Frame::Fields`]) writing one VTK unstructured grid a frame,
//! `DIR/fields/<case>_<n>.vtu` (XML, base64 binary, written by `vtkio`), each holding the
//! whole undeformed mesh (C3D8I as VTK hexahedra, C3D6 as wedges) with every field as
//! point data, and the index `DIR/<case>.pvd` that ParaView opens as one time series.
//!
//! Point data, named as Abaqus names its output: `U` (displacement, m, rigid motion
//! included: Warp By Vector with it gives the deformed corner), and on the contact pairs'
//! slave nodes `CSTATUS` (0 open, 1 slip, 2 stick), `CPRESS` (Pa), `CSHEAR1`, `CSHEAR2`
//! (Pa) and `CSLIP1`, `CSLIP2` (m), zero elsewhere
//! ([`crate::results::contact_fields`]); besides them `node`, the node's number in the
//! exported .inp and contact_nodes.csv. Cell data `part`: the part's index in the case.
//! The index is rewritten after every frame (through a temporary file), so a run stopped
//! early leaves a readable series; a resumed run keeps the frames before its checkpoint.

use super::OutputError;
use crate::discrete::Discretised;
use crate::mesh::ElementKind;
use crate::model::Model;
use crate::results::frames::Frame;
use std::path::{Path, PathBuf};
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataArray, DataSet, ElementType, IOBuffer,
    UnstructuredGridPiece, Version, VertexNumbers, Vtk,
};

/// The open series of a run's fields.
pub struct FieldsWriter {
    /// The run's folder.
    dir: PathBuf,
    /// The files' stem (the case's name).
    stem: String,
    points: Vec<f64>,
    connectivity: Vec<u64>,
    offsets: Vec<u64>,
    types: Vec<CellType>,
    parts: Vec<i32>,
    /// Every contact pair's slave nodes (global).
    slaves: Vec<Vec<usize>>,
    /// The frames written: time (s) and file, relative to the run's folder.
    entries: Vec<(f64, String)>,
}

impl FieldsWriter {
    /// A new series in `dir` (DIR/fields/ created) for the model's mesh; `stem` names the
    /// files.
    pub fn create(dir: &Path, stem: &str, m: &Model, disc: &Discretised) -> Result<FieldsWriter, OutputError> {
        let fields = dir.join("fields");
        std::fs::create_dir_all(&fields).map_err(OutputError::file("creating", &fields))?;
        let asm = &m.assembly;
        let points = disc.kinematics.x0.iter().flat_map(|x| [x.x, x.y, x.z]).collect();
        let (mut connectivity, mut offsets, mut types, mut parts) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (p, part) in asm.parts.iter().enumerate() {
            let off = asm.node_offsets[p] as u64;
            for e in &part.elements {
                // VTK's hexahedron and wedge take Abaqus' C3D8 and C3D6 node orders as they
                // are (checked in VTK 9.7: a C3D6's faces point out, its volume is positive)
                connectivity.extend(e.node_slice().iter().map(|&n| off + n as u64));
                offsets.push(connectivity.len() as u64);
                types.push(if e.kind == ElementKind::C3D6 { CellType::Wedge } else { CellType::Hexahedron });
                parts.push(p as i32);
            }
        }
        let slaves = (0..m.contacts.len()).map(|k| disc.contact_nodes(k)).collect();
        Ok(FieldsWriter {
            dir: dir.to_path_buf(),
            stem: super::entity_name(stem),
            points,
            connectivity,
            offsets,
            types,
            parts,
            slaves,
            entries: Vec::new(),
        })
    }

    /// The series of a resumed run: the index's frames up to `time` (s, the
    /// checkpoint's) are kept, the files of later ones removed.
    pub fn reopen(
        dir: &Path,
        stem: &str,
        m: &Model,
        disc: &Discretised,
        time: f64,
    ) -> Result<FieldsWriter, OutputError> {
        let mut w = FieldsWriter::create(dir, stem, m, disc)?;
        let index = w.index_path();
        let text = match std::fs::read_to_string(&index) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
            Err(e) => return Err(OutputError::File { what: "reading", path: index, source: e }),
        };
        for (t, file) in read_index(&text) {
            if t <= time {
                w.entries.push((t, file));
            } else {
                let _ = std::fs::remove_file(dir.join(&file));
            }
        }
        Ok(w)
    }

    /// `DIR/<case>.pvd`.
    pub fn index_path(&self) -> PathBuf {
        self.dir.join(format!("{}.pvd", self.stem))
    }

    /// The frames written so far: time (s) and file relative to the run's folder.
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// Writes a fields frame and the index; other frames are not its.
    pub fn take(&mut self, frame: &Frame) -> Result<(), OutputError> {
        let Frame::Fields { time, displacement, contact } = frame else { return Ok(()) };
        let n = self.points.len() / 3;
        let mut cstatus = vec![0u8; n];
        let mut cpress = vec![0f32; n];
        let mut cshear = [vec![0f32; n], vec![0f32; n]];
        let mut cslip = [vec![0f32; n], vec![0f32; n]];
        for (nodes, f) in self.slaves.iter().zip(contact) {
            for (i, &g) in nodes.iter().enumerate().filter(|(_, &g)| g < n) {
                cstatus[g] = f.cstatus[i];
                cpress[g] = f.cpress[i];
                for d in 0..2 {
                    cshear[d][g] = f.cshear[i][d];
                    cslip[d][g] = f.cslip[i][d];
                }
            }
        }
        let scalar = |name: &str, data: IOBuffer| {
            Attribute::DataArray(DataArray {
                name: name.into(),
                elem: ElementType::Scalars { num_comp: 1, lookup_table: None },
                data,
            })
        };
        let [cshear1, cshear2] = cshear;
        let [cslip1, cslip2] = cslip;
        let point = vec![
            Attribute::DataArray(DataArray {
                name: "U".into(),
                elem: ElementType::Vectors,
                data: IOBuffer::F64(displacement.iter().flatten().copied().collect()),
            }),
            scalar("CSTATUS", IOBuffer::U8(cstatus)),
            scalar("CPRESS", IOBuffer::F32(cpress)),
            scalar("CSHEAR1", IOBuffer::F32(cshear1)),
            scalar("CSHEAR2", IOBuffer::F32(cshear2)),
            scalar("CSLIP1", IOBuffer::F32(cslip1)),
            scalar("CSLIP2", IOBuffer::F32(cslip2)),
            scalar("node", IOBuffer::I32((1..=n as i32).collect())),
        ];
        let piece = UnstructuredGridPiece {
            points: IOBuffer::F64(self.points.clone()),
            cells: Cells {
                cell_verts: VertexNumbers::XML {
                    connectivity: self.connectivity.clone(),
                    offsets: self.offsets.clone(),
                },
                types: self.types.clone(),
            },
            data: Attributes { point, cell: vec![scalar("part", IOBuffer::I32(self.parts.clone()))] },
        };
        let vtk = Vtk {
            version: Version::new_xml(1, 0),
            title: format!("{} at {time:.6} s", self.stem),
            byte_order: ByteOrder::LittleEndian,
            data: DataSet::inline(piece),
            file_path: None,
        };
        let file = format!("fields/{}_{:06}.vtu", self.stem, self.entries.len());
        let path = self.dir.join(&file);
        vtk.export(&path).map_err(|e| OutputError::Fields { path: path.clone(), message: e.to_string() })?;
        self.entries.push((*time, file));
        self.write_index()
    }

    fn write_index(&self) -> Result<(), OutputError> {
        let mut text = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        // the times in full (the shortest text that reads back to the same f64), so that a
        // resumed run finds the frame of its checkpoint's time
        for (t, file) in &self.entries {
            text.push_str(&format!("    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{file}\"/>\n"));
        }
        text.push_str("  </Collection>\n</VTKFile>\n");
        let path = self.index_path();
        let tmp = path.with_extension("pvd.tmp");
        std::fs::write(&tmp, text).map_err(OutputError::file("writing", &tmp))?;
        std::fs::rename(&tmp, &path).map_err(OutputError::file("writing", &path))
    }
}

/// The frames of a .pvd index's text: time (s) and file, in order.
pub fn read_index(text: &str) -> Vec<(f64, String)> {
    let attr = |line: &str, name: &str| -> Option<String> {
        let start = line.find(&format!("{name}=\""))? + name.len() + 2;
        let len = line[start..].find('"')?;
        Some(line[start..start + len].to_string())
    };
    text.lines()
        .filter(|l| l.contains("<DataSet"))
        .filter_map(|l| Some((attr(l, "timestep")?.parse().ok()?, attr(l, "file")?)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_index_reads_back() {
        let text = "<VTKFile>\n<Collection>\n    <DataSet timestep=\"1.250000000e-2\" group=\"\" part=\"0\" file=\"fields/a_000003.vtu\"/>\n<DataSet timestep=\"x\" file=\"b\"/>\n</Collection>\n";
        assert_eq!(read_index(text), vec![(0.0125, "fields/a_000003.vtu".to_string())]);
    }
}
