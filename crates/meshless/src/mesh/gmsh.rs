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
    /// # Errors
    /// [`MeshError::MalformedMsh`] with the line of the first error, [`MeshError::UnsupportedElement`],
    /// [`MeshError::UnknownNode`].
    pub fn parse(bytes: &[u8]) -> Result<Self, MeshError> {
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
        let mut index_of_tag: HashMap<u64, usize> = HashMap::new();
        let mut positions = Vec::new();
        for block in &nodes.node_blocks {
            // Dense blocks number their nodes consecutively from the first tag of the block;
            // mshio keeps only the sparse map, so dense tags follow the global running count.
            let mut tags: Vec<(u64, usize)> = match &block.node_tags {
                Some(map) => map.iter().map(|(&t, &i)| (t, i)).collect(),
                None => Vec::new(),
            };
            if tags.is_empty() {
                let first = positions.len() as u64 + nodes.min_node_tag;
                tags = (0..block.nodes.len()).map(|i| (first + i as u64, i)).collect();
            }
            let base = positions.len();
            for (tag, local) in tags {
                index_of_tag.insert(tag, base + local);
            }
            positions.extend(block.nodes.iter().map(|n| [n.x, n.y, n.z]));
        }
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
        for block in &elements.element_blocks {
            let block_dimension = dimension_of(block.element_type).expect("checked above");
            let tag = physical.get(&(block.entity_dim, block.entity_tag)).copied();
            if block_dimension != dimension && !(block_dimension + 1 == dimension && tag.is_some())
            {
                continue;
            }
            for element in &block.elements {
                let vertices = element
                    .nodes
                    .iter()
                    .map(|n| {
                        index_of_tag.get(n).copied().ok_or(MeshError::UnknownNode {
                            element: element.element_tag,
                            node: *n,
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
