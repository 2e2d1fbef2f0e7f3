//! Import of gmsh `.msh` 4.1 files (ASCII or binary, parsed by mshio): triangles and
//! quadrilaterals (2-D meshes), tetrahedra and hexahedra (3-D meshes). Elements of dimension
//! `d − 1` in entities with physical groups become boundary tags `(face, group)`; points and
//! other lower-dimensional elements are ignored, and any other element type is an error.

use super::error::MeshError;
use super::topology::Topology;
use super::Mesh;
use crate::Point;
use mshio::mshfile::ElementType;
use std::collections::HashMap;

/// The cells of a parsed `.msh` file, before they are embedded in `R^N`.
#[derive(Clone, Debug)]
pub struct GmshMesh {
    dimension: usize,
    positions: Vec<[f64; 3]>,
    cells: Vec<Vec<usize>>,
    /// `(element tag, physical group, vertices)` of tagged boundary elements.
    boundary_elements: Vec<(u64, i32, Vec<usize>)>,
}

fn line_of(input: &[u8], rest: &[u8]) -> usize {
    let consumed = input.len().saturating_sub(rest.len());
    1 + input[..consumed].iter().filter(|&&b| b == b'\n').count()
}

impl GmshMesh {
    /// Parses the bytes of a `.msh` 4.1 file.
    ///
    /// Elements are mapped to nodes through the node tags, which gmsh 4.1 allows in any order,
    /// with gaps and in several blocks in any order; the vertices of the mesh are numbered by
    /// increasing tag, so all these files give the same mesh as the file with sorted tags.
    ///
    /// # Errors
    /// [`MeshError::MalformedMsh`] with the line of the first error, [`MeshError::UnsupportedElement`],
    /// [`MeshError::DuplicateNodeTag`] and [`MeshError::UnknownNode`] (a dangling tag), both
    /// with their lines.
    pub fn parse(bytes: &[u8]) -> Result<Self, MeshError> {
        check_format_line(bytes)?;
        let file = mshio::parse_msh_bytes(bytes).map_err(|error| {
            let (rest, message) = error
                .begin_msh_errors()
                .next()
                .or(error.backtrace.first())
                .map(|(rest, kind)| (*rest, kind.to_string()))
                .unwrap_or((bytes, "unreadable file".to_string()));
            MeshError::MalformedMsh {
                line: line_of(bytes, rest),
                message,
            }
        })?;
        let nodes = file.data.nodes.ok_or(MeshError::MalformedMsh {
            line: 1,
            message: "no $Nodes section".into(),
        })?;
        let elements = file.data.elements.ok_or(MeshError::MalformedMsh {
            line: 1,
            message: "no $Elements section".into(),
        })?;
        let scanned = scan_sections(bytes, &file.header, &elements)?;
        // Vertices are numbered by increasing node tag, so that any order of tags and blocks
        // in the file gives the same mesh as the sorted file.
        let mut tagged: Vec<(u64, usize)> = Vec::with_capacity(scanned.node_tags.len());
        let block_positions: Vec<[f64; 3]> = nodes
            .node_blocks
            .iter()
            .flat_map(|block| block.nodes.iter().map(|n| [n.x, n.y, n.z]))
            .collect();
        if block_positions.len() != scanned.node_tags.len() {
            return Err(MeshError::MalformedMsh {
                line: scanned.nodes_line,
                message: format!(
                    "{} node tags for {} node coordinates",
                    scanned.node_tags.len(),
                    block_positions.len()
                ),
            });
        }
        for (position, &(tag, _)) in scanned.node_tags.iter().enumerate() {
            tagged.push((tag, position));
        }
        tagged.sort_unstable();
        if let Some(pair) = tagged.windows(2).find(|w| w[0].0 == w[1].0) {
            let (first, second) = (pair[0].1.min(pair[1].1), pair[0].1.max(pair[1].1));
            return Err(MeshError::DuplicateNodeTag {
                tag: pair[0].0,
                line: scanned.node_tags[second].1,
                first_line: scanned.node_tags[first].1,
            });
        }
        let index_of_tag: HashMap<u64, usize> = tagged
            .iter()
            .enumerate()
            .map(|(index, &(tag, _))| (tag, index))
            .collect();
        let positions: Vec<[f64; 3]> = tagged.iter().map(|&(_, p)| block_positions[p]).collect();
        let physical: HashMap<(i32, i32), i32> = file
            .data
            .entities
            .iter()
            .flat_map(|e| {
                let curves = e
                    .curves
                    .iter()
                    .map(|c| ((1, c.tag), c.physical_tags.first().copied()));
                let surfaces = e
                    .surfaces
                    .iter()
                    .map(|s| ((2, s.tag), s.physical_tags.first().copied()));
                let points = e
                    .points
                    .iter()
                    .map(|p| ((0, p.tag), p.physical_tags.first().copied()));
                points.chain(curves).chain(surfaces).collect::<Vec<_>>()
            })
            .filter_map(|(key, tag)| tag.map(|t| (key, t)))
            .collect();
        let dimension_of = |t: ElementType| match t {
            ElementType::Pnt => Some(0),
            ElementType::Lin2 => Some(1),
            ElementType::Tri3 | ElementType::Qua4 => Some(2),
            ElementType::Tet4 | ElementType::Hex8 => Some(3),
            _ => None,
        };
        let mut dimension = 0;
        for block in &elements.element_blocks {
            match dimension_of(block.element_type) {
                Some(d) => dimension = dimension.max(d),
                None => {
                    let element = block.elements.first().map_or(0, |e| e.element_tag);
                    return Err(MeshError::UnsupportedElement {
                        element,
                        element_type: format!("{:?}", block.element_type),
                    });
                }
            }
        }
        if dimension < 2 {
            return Err(MeshError::MalformedMsh {
                line: 1,
                message: "no 2-D or 3-D elements".into(),
            });
        }
        let mut cells = Vec::new();
        let mut boundary_elements = Vec::new();
        let mut element_index = 0;
        for block in &elements.element_blocks {
            let block_dimension = dimension_of(block.element_type).expect("checked above");
            let first_element = element_index;
            element_index += block.elements.len();
            let tag = physical.get(&(block.entity_dim, block.entity_tag)).copied();
            if block_dimension != dimension && !(block_dimension + 1 == dimension && tag.is_some())
            {
                continue;
            }
            for (k, element) in block.elements.iter().enumerate() {
                let vertices = element
                    .nodes
                    .iter()
                    .map(|n| {
                        index_of_tag.get(n).copied().ok_or(MeshError::UnknownNode {
                            element: element.element_tag,
                            node: *n,
                            line: scanned
                                .element_lines
                                .get(first_element + k)
                                .copied()
                                .unwrap_or(scanned.elements_line),
                        })
                    })
                    .collect::<Result<Vec<usize>, _>>()?;
                if block_dimension == dimension {
                    cells.push(vertices);
                } else {
                    boundary_elements.push((element.element_tag, tag.expect("tagged"), vertices));
                }
            }
        }
        Ok(Self {
            dimension,
            positions,
            cells,
            boundary_elements,
        })
    }

    /// Reads and parses a `.msh` file.
    ///
    /// # Errors
    /// [`MeshError::Io`] and the errors of [`GmshMesh::parse`].
    pub fn read(path: impl AsRef<std::path::Path>) -> Result<Self, MeshError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| MeshError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::parse(&bytes)
    }

    /// The intrinsic dimension: 2 for triangles/quadrilaterals, 3 for tetrahedra/hexahedra.
    pub fn dimension(&self) -> usize {
        self.dimension
    }

    /// Embeds the cells in `R^N` (the first `N` coordinates; the others must vanish).
    ///
    /// # Errors
    /// A node with a nonzero dropped coordinate, the topology and geometry errors of
    /// [`Mesh::new`], and [`MeshError::UnmatchedBoundaryElement`].
    ///
    /// # Panics
    /// If `N` is below the mesh dimension or above 3.
    pub fn into_mesh<const N: usize>(self) -> Result<Mesh<N>, MeshError> {
        assert!(
            N >= self.dimension && N <= 3,
            "a {}-D gmsh mesh in R^{N}",
            self.dimension
        );
        let mut vertices = Vec::with_capacity(self.positions.len());
        for (vertex, x) in self.positions.iter().enumerate() {
            if x[N..].iter().any(|&c| c != 0.0) {
                return Err(MeshError::InvalidParameter {
                    name: "embedding",
                    message: format!("node {vertex} has a nonzero coordinate beyond the first {N}"),
                });
            }
            vertices.push(Point::<N>::from_fn(|k, _| x[k]));
        }
        let topology = if self.dimension == 2 {
            Topology::from_polygons(vertices.len(), &self.cells)?
        } else {
            let tets: Vec<[usize; 4]> = self
                .cells
                .iter()
                .filter_map(|c| c.as_slice().try_into().ok())
                .collect();
            let hexes: Vec<[usize; 8]> = self
                .cells
                .iter()
                .filter_map(|c| c.as_slice().try_into().ok())
                .collect();
            if hexes.is_empty() {
                Topology::from_tetrahedra(vertices.len(), &tets)?
            } else if tets.is_empty() {
                Topology::from_hexahedra(vertices.len(), &hexes)?
            } else {
                let faces = |c: &Vec<usize>| -> Vec<Vec<usize>> {
                    let table: &[&[usize]] = if c.len() == 4 {
                        &[&[0, 2, 1], &[0, 1, 3], &[0, 3, 2], &[1, 2, 3]]
                    } else {
                        &[
                            &[0, 3, 2, 1],
                            &[4, 5, 6, 7],
                            &[0, 1, 5, 4],
                            &[1, 2, 6, 5],
                            &[2, 3, 7, 6],
                            &[3, 0, 4, 7],
                        ]
                    };
                    table.iter().map(|f| f.iter().map(|&i| c[i]).collect()).collect()
                };
                let polyhedra: Vec<Vec<Vec<usize>>> = self.cells.iter().map(faces).collect();
                Topology::from_polyhedra(vertices.len(), &polyhedra)?
            }
        };
        let mut face_of_vertices: HashMap<Vec<usize>, usize> = HashMap::new();
        let d = topology.dimension();
        for face in topology.boundary_faces() {
            face_of_vertices.insert(sorted_closure_vertices(&topology, d - 1, face), face);
        }
        let mut tags = Vec::with_capacity(self.boundary_elements.len());
        for (element, tag, mut vertices) in self.boundary_elements {
            vertices.sort_unstable();
            let face = face_of_vertices
                .get(&vertices)
                .copied()
                .ok_or(MeshError::UnmatchedBoundaryElement { element, tag })?;
            tags.push((face, tag));
        }
        Ok(Mesh::new(vertices, topology)?.with_boundary_tags(tags))
    }
}

fn sorted_closure_vertices(topology: &Topology, p: usize, cell: usize) -> Vec<usize> {
    let mut cells = vec![cell];
    for q in (1..=p).rev() {
        let mut lower: Vec<usize> = cells
            .iter()
            .flat_map(|&c| topology.facets(q, c).map(|(f, _)| f))
            .collect();
        lower.sort_unstable();
        lower.dedup();
        cells = lower;
    }
    cells
}

/// What mshio does not keep: every node tag in file order with its line, and the line of every
/// element (ASCII files; binary files report the line of the section header).
struct ScannedSections {
    node_tags: Vec<(u64, usize)>,
    nodes_line: usize,
    element_lines: Vec<usize>,
    elements_line: usize,
}

/// Byte offset just past the line `header` (e.g. `$Nodes`) and the 1-based line of `header`.
fn section_start(bytes: &[u8], header: &[u8]) -> Option<(usize, usize)> {
    let mut start = 0;
    let mut line = 1;
    while start < bytes.len() {
        let end = bytes[start..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |p| start + p);
        if bytes[start..end].trim_ascii() == header {
            return Some(((end + 1).min(bytes.len()), line));
        }
        start = end + 1;
        line += 1;
    }
    None
}

/// Whitespace-separated tokens of an ASCII section with their 1-based lines.
struct Tokens<'a> {
    bytes: &'a [u8],
    at: usize,
    line: usize,
}

impl<'a> Tokens<'a> {
    fn next_token(&mut self) -> Option<(&'a [u8], usize)> {
        while self.at < self.bytes.len() && self.bytes[self.at].is_ascii_whitespace() {
            if self.bytes[self.at] == b'\n' {
                self.line += 1;
            }
            self.at += 1;
        }
        let start = self.at;
        while self.at < self.bytes.len() && !self.bytes[self.at].is_ascii_whitespace() {
            self.at += 1;
        }
        (self.at > start).then(|| (&self.bytes[start..self.at], self.line))
    }

    fn integer(&mut self) -> Result<(u64, usize), MeshError> {
        let line = self.line;
        let (token, line) = self.next_token().ok_or(MeshError::MalformedMsh {
            line,
            message: "unexpected end of section".into(),
        })?;
        let value = std::str::from_utf8(token)
            .ok()
            .and_then(|t| t.parse::<i64>().ok())
            .ok_or_else(|| MeshError::MalformedMsh {
                line,
                message: format!(
                    "expected an integer, got `{}`",
                    String::from_utf8_lossy(token)
                ),
            })?;
        Ok((value.max(0) as u64, line))
    }

    fn skip(&mut self, count: u64) -> Result<(), MeshError> {
        for _ in 0..count {
            let line = self.line;
            self.next_token().ok_or(MeshError::MalformedMsh {
                line,
                message: "unexpected end of section".into(),
            })?;
        }
        Ok(())
    }
}

/// Fixed-size binary reader of a section, in the file's endianness.
struct Binary<'a> {
    bytes: &'a [u8],
    at: usize,
    size_t: usize,
    big_endian: bool,
    line: usize,
}

impl Binary<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], MeshError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or(MeshError::MalformedMsh {
            line: self.line,
            message: "binary section ends early".into(),
        })?;
        let slice = &self.bytes[self.at..end];
        self.at = end;
        Ok(slice)
    }

    fn unsigned(&mut self, n: usize) -> Result<u64, MeshError> {
        let big_endian = self.big_endian;
        let raw = self.take(n)?;
        let mut value = 0u64;
        for k in 0..n {
            let byte = if big_endian { raw[k] } else { raw[n - 1 - k] };
            value = (value << 8) | u64::from(byte);
        }
        Ok(value)
    }

    fn size_t(&mut self) -> Result<u64, MeshError> {
        self.unsigned(self.size_t)
    }

    fn skip(&mut self, n: u64) -> Result<(), MeshError> {
        let n = usize::try_from(n).map_err(|_| MeshError::MalformedMsh {
            line: self.line,
            message: "binary section ends early".into(),
        })?;
        self.take(n).map(|_| ())
    }
}

fn missing(name: &str) -> MeshError {
    MeshError::MalformedMsh {
        line: 1,
        message: format!("no {name} section"),
    }
}

/// Re-reads the `$Nodes` section (for its tags, which mshio drops when they are contiguous and
/// deduplicates otherwise) and, in ASCII files, the lines of the `$Elements` section.
fn scan_sections(
    bytes: &[u8],
    header: &mshio::mshfile::MshHeader,
    elements: &mshio::mshfile::Elements<u64, i32>,
) -> Result<ScannedSections, MeshError> {
    let (nodes_at, nodes_line) =
        section_start(bytes, b"$Nodes").ok_or_else(|| missing("$Nodes"))?;
    let (elements_at, elements_line) =
        section_start(bytes, b"$Elements").ok_or_else(|| missing("$Elements"))?;
    let mut node_tags = Vec::new();
    let mut element_lines = Vec::new();
    if header.file_type == 1 {
        // The integer 1 right after the `$MeshFormat` line tells the byte order.
        let (format_at, _) =
            section_start(bytes, b"$MeshFormat").ok_or_else(|| missing("$MeshFormat"))?;
        let after_format = bytes[format_at..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |p| format_at + p + 1);
        let big_endian = bytes.get(after_format..after_format + 4) == Some(&[0, 0, 0, 1][..]);
        let mut reader = Binary {
            bytes,
            at: nodes_at,
            size_t: header.size_t_size,
            big_endian,
            line: nodes_line,
        };
        let blocks = reader.size_t()?;
        reader.skip(3 * header.size_t_size as u64)?;
        for _ in 0..blocks {
            reader.skip(3 * header.int_size as u64)?;
            let n = reader.size_t()?;
            for _ in 0..n {
                node_tags.push((reader.size_t()?, nodes_line));
            }
            reader.skip(n.saturating_mul(3 * header.float_size as u64))?;
        }
    } else {
        let mut tokens = Tokens {
            bytes: &bytes[nodes_at..],
            at: 0,
            line: nodes_line + 1,
        };
        let (blocks, _) = tokens.integer()?;
        tokens.skip(3)?;
        for _ in 0..blocks {
            tokens.skip(3)?;
            let (n, _) = tokens.integer()?;
            for _ in 0..n {
                node_tags.push(tokens.integer()?);
            }
            tokens.skip(n.saturating_mul(3))?;
        }
        let mut tokens = Tokens {
            bytes: &bytes[elements_at..],
            at: 0,
            line: elements_line + 1,
        };
        tokens.skip(4)?;
        for block in &elements.element_blocks {
            tokens.skip(4)?;
            for element in &block.elements {
                element_lines.push(tokens.integer()?.1);
                tokens.skip(element.nodes.len() as u64)?;
            }
        }
    }
    Ok(ScannedSections {
        node_tags,
        nodes_line,
        element_lines,
        elements_line,
    })
}

/// Checks the `$MeshFormat` line `4.1 FILE-TYPE DATA-SIZE` before mshio reads it: mshio panics
/// on a data size whose digits overflow (found by fuzzing, `tests/fuzz_corpus/gmsh/`), and only
/// data sizes of 4 and 8 bytes are meaningful.
fn check_format_line(bytes: &[u8]) -> Result<(), MeshError> {
    let Some((at, line)) = section_start(bytes, b"$MeshFormat") else {
        return Ok(()); // mshio reports the missing header with its line
    };
    let end = bytes[at..]
        .iter()
        .position(|&b| b == b'\n')
        .map_or(bytes.len(), |p| at + p);
    let text = String::from_utf8_lossy(&bytes[at..end]);
    let fields: Vec<&str> = text.split_whitespace().collect();
    let malformed = |message: String| MeshError::MalformedMsh {
        line: line + 1,
        message,
    };
    if let Some(size) = fields.get(2) {
        match size.parse::<u64>() {
            Ok(4 | 8) => {}
            _ => {
                return Err(malformed(format!(
                    "data size `{size}` must be 4 or 8 (bytes of size_t)"
                )))
            }
        }
    }
    Ok(())
}
