//! Structured meshes of rectangles (`Mesh`) and of bricks (`HexMesh`) built from tagged
//! blocks; both are a [`Grid`] of dimension D, which is what element values, DOF maps and
//! writers need to know of a mesh.
//!
//! A mesh is a tensor grid: the x axis is cut into segments at `breaks` (block edges),
//! each segment divided into equal cells; likewise y. Every cell takes the tag of the
//! block (x segment, y segment) it lies in, so layers, hinges and block patterns are
//! just tag functions. Quadratic meshes carry the 9-node and cubic meshes the 16-node
//! Lagrange element, their nodes equally spaced in each cell.

/// Element order of the quadrilaterals.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Order {
    /// 4-node bilinear quadrilateral.
    Linear,
    /// 9-node biquadratic Lagrange quadrilateral.
    Quadratic,
    /// 16-node bicubic Lagrange quadrilateral.
    Cubic,
}

/// Local (column, row) of each element node on the cell's (p+1) × (p+1) node grid, in VTK
/// Lagrange order: the corners counter-clockwise from (−1, −1), then the edge nodes
/// (bottom and top left to right, right and left bottom to top), then the interior row
/// by row. Q9 is the biquadratic quad of VTK in this order.
const Q4_GRID: [(usize, usize); 4] = [(0, 0), (1, 0), (1, 1), (0, 1)];
const Q9_GRID: [(usize, usize); 9] = [(0, 0), (2, 0), (2, 2), (0, 2), (1, 0), (2, 1), (1, 2), (0, 1), (1, 1)];
const Q16_GRID: [(usize, usize); 16] = [
    (0, 0),
    (3, 0),
    (3, 3),
    (0, 3),
    (1, 0),
    (2, 0),
    (3, 1),
    (3, 2),
    (1, 3),
    (2, 3),
    (0, 1),
    (0, 2),
    (1, 1),
    (2, 1),
    (1, 2),
    (2, 2),
];

/// The most nodes an element has (Q16), for fixed-size element scratch.
pub const MAX_NODES: usize = 16;

/// What the dimension-generic toolkit reads of a mesh: reference node positions and the
/// connectivity of its tensor-product Lagrange cells of one order, node order
/// [`Order::cell_grid`] (VTK's Lagrange numbering).
pub trait Grid<const D: usize> {
    fn order(&self) -> Order;
    fn points(&self) -> &[[f64; D]];
    fn n_cells(&self) -> usize;
    fn cell(&self, e: usize) -> &[usize];
}

impl Grid<2> for Mesh {
    fn order(&self) -> Order {
        self.order
    }
    fn points(&self) -> &[[f64; 2]] {
        &self.nodes
    }
    fn n_cells(&self) -> usize {
        self.n_elements()
    }
    fn cell(&self, e: usize) -> &[usize] {
        self.element(e)
    }
}

impl Order {
    /// Nodes of the cell in dimension `dim`: (p + 1)^dim.
    pub fn nodes_per_cell(self, dim: usize) -> usize {
        (self.step() + 1).pow(dim as u32)
    }

    /// Local grid position of each cell node in dimension D, in connectivity order (VTK's
    /// Lagrange numbering). D = 2 is [`Order::local_grid`]. D = 3: the corners (bottom
    /// face counter-clockwise, then the top), the edges (bottom: along x at y = 0, along y
    /// at x = 1, along x at y = 1, along y at x = 0; the same on top; then the vertical
    /// edges from corners 0–3), each in increasing parameter; the faces x = 0, x = 1,
    /// y = 0, y = 1, z = 0, z = 1, each with its lower axis fastest; the interior with x
    /// fastest. Q8 is VTK's hexahedron and Q27 its triquadratic hexahedron in this order.
    pub fn cell_grid<const D: usize>(self) -> Vec<[usize; D]> {
        let p = self.step();
        let put = |v: [usize; 3]| {
            let mut o = [0; D];
            o.copy_from_slice(&v[..D]);
            o
        };
        if D == 2 {
            return self.local_grid().iter().map(|&(i, j)| put([i, j, 0])).collect();
        }
        let inner: Vec<usize> = (1..p).collect();
        let mut g: Vec<[usize; 3]> = Vec::with_capacity(self.nodes_per_cell(3));
        for k in [0, p] {
            g.extend([[0, 0, k], [p, 0, k], [p, p, k], [0, p, k]]);
        }
        for k in [0, p] {
            g.extend(inner.iter().map(|&t| [t, 0, k]));
            g.extend(inner.iter().map(|&t| [p, t, k]));
            g.extend(inner.iter().map(|&t| [t, p, k]));
            g.extend(inner.iter().map(|&t| [0, t, k]));
        }
        for (i, j) in [(0, 0), (p, 0), (p, p), (0, p)] {
            g.extend(inner.iter().map(|&t| [i, j, t]));
        }
        for i in [0, p] {
            g.extend(inner.iter().flat_map(|&k| inner.iter().map(move |&j| [i, j, k])));
        }
        for j in [0, p] {
            g.extend(inner.iter().flat_map(|&k| inner.iter().map(move |&i| [i, j, k])));
        }
        for k in [0, p] {
            g.extend(inner.iter().flat_map(|&j| inner.iter().map(move |&i| [i, j, k])));
        }
        for &k in &inner {
            g.extend(inner.iter().flat_map(|&j| inner.iter().map(move |&i| [i, j, k])));
        }
        g.into_iter().map(put).collect()
    }

    pub fn nodes_per_element(self) -> usize {
        match self {
            Order::Linear => 4,
            Order::Quadratic => 9,
            Order::Cubic => 16,
        }
    }
    /// Node spacings per cell along one axis: the polynomial degree.
    pub fn step(self) -> usize {
        match self {
            Order::Linear => 1,
            Order::Quadratic => 2,
            Order::Cubic => 3,
        }
    }
    /// Local grid position of each element node, in connectivity order.
    pub fn local_grid(self) -> &'static [(usize, usize)] {
        match self {
            Order::Linear => &Q4_GRID,
            Order::Quadratic => &Q9_GRID,
            Order::Cubic => &Q16_GRID,
        }
    }
    /// Element nodes along the boundary, counter-clockwise from the first corner (for
    /// outlines that keep deformed edges curved).
    pub fn boundary_loop(self) -> &'static [usize] {
        match self {
            Order::Linear => &[0, 1, 2, 3],
            Order::Quadratic => &[0, 4, 1, 5, 2, 6, 3, 7],
            Order::Cubic => &[0, 4, 5, 1, 6, 7, 2, 9, 8, 3, 11, 10],
        }
    }
}

/// One axis of a structured mesh: block edges and the cell count inside each block.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    pub breaks: Vec<f64>,
    pub divisions: Vec<usize>,
}

impl Axis {
    /// Blocks of the given widths starting at `origin`, `divisions[i]` cells in block i.
    pub fn from_widths(origin: f64, widths: &[f64], divisions: &[usize]) -> Self {
        let mut breaks = vec![origin];
        for w in widths {
            breaks.push(breaks[breaks.len() - 1] + w);
        }
        Self { breaks, divisions: divisions.to_vec() }
    }

    /// A single block [a, b] with n cells.
    pub fn uniform(a: f64, b: f64, n: usize) -> Self {
        Self { breaks: vec![a, b], divisions: vec![n] }
    }

    fn cell_edges(&self) -> (Vec<f64>, Vec<usize>) {
        let mut edges = vec![self.breaks[0]];
        let mut segment = Vec::new();
        for (s, &n) in self.divisions.iter().enumerate() {
            let (a, b) = (self.breaks[s], self.breaks[s + 1]);
            for k in 1..=n {
                edges.push(a + (b - a) * k as f64 / n as f64);
                segment.push(s);
            }
        }
        (edges, segment)
    }
}

/// Edges of the rectangular domain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Left,
    Right,
    Bottom,
    Top,
}

#[derive(Clone, Debug)]
pub struct Mesh {
    pub order: Order,
    pub nodes: Vec<[f64; 2]>,
    /// Connectivity, `nodes_per_element` entries per element. Node order follows VTK:
    /// corners counter-clockwise from (−1, −1), then edge midpoints (bottom, right, top,
    /// left), then the centre.
    pub connectivity: Vec<usize>,
    /// Block tag of each element.
    pub tags: Vec<u32>,
    /// Node grid size (columns, rows).
    pub grid: (usize, usize),
    /// Cell grid size (columns, rows).
    pub cells: (usize, usize),
}

impl Mesh {
    /// Builds the mesh; `tag(ix, iy)` gives the tag of block (x segment ix, y segment iy).
    pub fn structured(x: &Axis, y: &Axis, order: Order, tag: impl Fn(usize, usize) -> u32) -> Self {
        let (xe, xs) = x.cell_edges();
        let (ye, ys) = y.cell_edges();
        let st = order.step();
        let (ncx, ncy) = (xe.len() - 1, ye.len() - 1);
        let coords = |edges: &[f64]| -> Vec<f64> {
            let mut c = Vec::with_capacity((edges.len() - 1) * st + 1);
            for w in edges.windows(2) {
                for k in 0..st {
                    c.push(w[0] + (w[1] - w[0]) * k as f64 / st as f64);
                }
            }
            c.push(edges[edges.len() - 1]);
            c
        };
        let (xn, yn) = (coords(&xe), coords(&ye));
        let (gx, gy) = (xn.len(), yn.len());
        let mut nodes = Vec::with_capacity(gx * gy);
        for yv in &yn {
            for xv in &xn {
                nodes.push([*xv, *yv]);
            }
        }
        let id = |i: usize, j: usize| j * gx + i;
        let mut connectivity = Vec::with_capacity(ncx * ncy * order.nodes_per_element());
        let mut tags = Vec::with_capacity(ncx * ncy);
        for cy in 0..ncy {
            for cx in 0..ncx {
                let (i, j) = (cx * st, cy * st);
                connectivity.extend(order.local_grid().iter().map(|&(a, b)| id(i + a, j + b)));
                tags.push(tag(xs[cx], ys[cy]));
            }
        }
        Mesh { order, nodes, connectivity, tags, grid: (gx, gy), cells: (ncx, ncy) }
    }

    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    pub fn n_elements(&self) -> usize {
        self.tags.len()
    }

    pub fn element(&self, e: usize) -> &[usize] {
        let n = self.order.nodes_per_element();
        &self.connectivity[e * n..(e + 1) * n]
    }

    /// Node index at grid position (column i, row j).
    pub fn grid_node(&self, i: usize, j: usize) -> usize {
        j * self.grid.0 + i
    }

    /// Nodes on one edge of the domain, ordered along it (left→right, bottom→top).
    pub fn side_nodes(&self, side: Side) -> Vec<usize> {
        let (gx, gy) = self.grid;
        match side {
            Side::Left => (0..gy).map(|j| self.grid_node(0, j)).collect(),
            Side::Right => (0..gy).map(|j| self.grid_node(gx - 1, j)).collect(),
            Side::Bottom => (0..gx).map(|i| self.grid_node(i, 0)).collect(),
            Side::Top => (0..gx).map(|i| self.grid_node(i, gy - 1)).collect(),
        }
    }

    /// Nodes of the grid row closest to height `y`, ordered left to right.
    pub fn row_nodes_near(&self, y: f64) -> Vec<usize> {
        let (gx, gy) = self.grid;
        let j = (0..gy)
            .min_by(|&a, &b| {
                let da = (self.nodes[self.grid_node(0, a)][1] - y).abs();
                let db = (self.nodes[self.grid_node(0, b)][1] - y).abs();
                da.total_cmp(&db)
            })
            .unwrap_or(0);
        (0..gx).map(|i| self.grid_node(i, j)).collect()
    }

    /// Per grid column (left to right), the nodes and weights that interpolate a nodal
    /// field at height `y` with the elements' own shape functions along the column: the FE
    /// field itself, whether `y` lies on a node row or between two (a midline at h/2 of an
    /// uneven layer mesh).
    pub fn row_interpolant(&self, y: f64) -> Vec<Vec<(usize, f64)>> {
        let (gx, gy) = self.grid;
        let ys: Vec<f64> = (0..gy).map(|j| self.nodes[self.grid_node(0, j)][1]).collect();
        let weights = self.axis_weights(&ys, y);
        (0..gx).map(|i| weights.iter().map(|&(j, w)| (self.grid_node(i, j), w)).collect()).collect()
    }

    /// Nodes and shape-function weights that interpolate a nodal field at point `p` of the
    /// structured grid (tensor product of the 1-D Lagrange weights along x and y).
    pub fn point_interpolant(&self, p: [f64; 2]) -> Vec<(usize, f64)> {
        let (gx, gy) = self.grid;
        let xs: Vec<f64> = (0..gx).map(|i| self.nodes[self.grid_node(i, 0)][0]).collect();
        let ys: Vec<f64> = (0..gy).map(|j| self.nodes[self.grid_node(0, j)][1]).collect();
        let (wx, wy) = (self.axis_weights(&xs, p[0]), self.axis_weights(&ys, p[1]));
        wx.iter()
            .flat_map(|&(i, a)| wy.iter().map(move |&(j, b)| (i, j, a * b)))
            .map(|(i, j, w)| (self.grid_node(i, j), w))
            .collect()
    }

    /// 1-D Lagrange weights at `v` on the grid line coordinates `c` (exactly one node
    /// with weight 1 when `v` is a node).
    fn axis_weights(&self, c: &[f64], v: f64) -> Vec<(usize, f64)> {
        let n = c.len();
        let st = self.order.step();
        let tol = 1e-12 * (c[n - 1] - c[0]).abs();
        if let Some(j) = c.iter().position(|x| (x - v).abs() <= tol) {
            return vec![(j, 1.0)];
        }
        let n_cells = (n - 1) / st;
        let k = (0..n_cells).find(|&k| v <= c[(k + 1) * st]).unwrap_or(n_cells - 1);
        let j0 = k * st;
        let eta = 2.0 * (v - c[j0]) / (c[j0 + st] - c[j0]) - 1.0;
        let (w, _) = crate::fe::element::lagrange_1d(st, eta);
        (0..=st).map(|k| (j0 + k, w[k])).collect()
    }

    /// Nodes of the grid column closest to abscissa `x`, ordered bottom to top.
    pub fn column_nodes_near(&self, x: f64) -> Vec<usize> {
        let (gx, gy) = self.grid;
        let i = (0..gx)
            .min_by(|&a, &b| {
                let da = (self.nodes[self.grid_node(a, 0)][0] - x).abs();
                let db = (self.nodes[self.grid_node(b, 0)][0] - x).abs();
                da.total_cmp(&db)
            })
            .unwrap_or(0);
        (0..gy).map(|j| self.grid_node(i, j)).collect()
    }

    /// The node closest to point `p`.
    pub fn nearest_node(&self, p: [f64; 2]) -> usize {
        let d2 = |q: &[f64; 2]| (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
        (0..self.n_nodes()).min_by(|&a, &b| d2(&self.nodes[a]).total_cmp(&d2(&self.nodes[b]))).unwrap_or(0)
    }

    /// Bounding box [xmin, xmax, ymin, ymax] of the reference configuration.
    pub fn bounds(&self) -> [f64; 4] {
        let mut b = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
        for n in &self.nodes {
            b[0] = b[0].min(n[0]);
            b[1] = b[1].max(n[0]);
            b[2] = b[2].min(n[1]);
            b[3] = b[3].max(n[1]);
        }
        b
    }

    /// Smallest cell size, for reporting mesh density.
    pub fn min_cell_size(&self) -> f64 {
        let mut h = f64::INFINITY;
        for e in 0..self.n_elements() {
            let c = self.element(e);
            let (a, b, d) = (self.nodes[c[0]], self.nodes[c[1]], self.nodes[c[3]]);
            h = h.min((b[0] - a[0]).abs()).min((d[1] - a[1]).abs());
        }
        h
    }
}

/// Faces of the brick domain of a [`HexMesh`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Face {
    XMin,
    XMax,
    YMin,
    YMax,
    ZMin,
    ZMax,
}

/// A structured mesh of bricks: the tensor grid of three [`Axis`], each cell tagged by the
/// block (x, y, z segment) it lies in, as [`Mesh`] is in the plane. Nodes are numbered x
/// fastest, then y, then z.
#[derive(Clone, Debug)]
pub struct HexMesh {
    pub order: Order,
    pub nodes: Vec<[f64; 3]>,
    /// Connectivity, `(p + 1)³` entries per element in [`Order::cell_grid`] order.
    pub connectivity: Vec<usize>,
    pub tags: Vec<u32>,
    /// Node grid size along x, y, z.
    pub grid: [usize; 3],
    /// Cell grid size along x, y, z.
    pub cells: [usize; 3],
}

impl HexMesh {
    /// Builds the mesh; `tag(ix, iy, iz)` gives the tag of block (ix, iy, iz).
    pub fn structured(axes: [&Axis; 3], order: Order, tag: impl Fn(usize, usize, usize) -> u32) -> Self {
        let st = order.step();
        let mut coords = Vec::new();
        let mut segments = Vec::new();
        for ax in axes {
            let (edges, seg) = ax.cell_edges();
            let mut c = Vec::with_capacity((edges.len() - 1) * st + 1);
            for w in edges.windows(2) {
                for k in 0..st {
                    c.push(w[0] + (w[1] - w[0]) * k as f64 / st as f64);
                }
            }
            c.push(edges[edges.len() - 1]);
            coords.push(c);
            segments.push(seg);
        }
        let grid = [coords[0].len(), coords[1].len(), coords[2].len()];
        let cells = [segments[0].len(), segments[1].len(), segments[2].len()];
        let mut nodes = Vec::with_capacity(grid.iter().product());
        for z in &coords[2] {
            for y in &coords[1] {
                for x in &coords[0] {
                    nodes.push([*x, *y, *z]);
                }
            }
        }
        let id = |i: usize, j: usize, k: usize| (k * grid[1] + j) * grid[0] + i;
        let local = order.cell_grid::<3>();
        let mut connectivity = Vec::with_capacity(cells.iter().product::<usize>() * local.len());
        let mut tags = Vec::with_capacity(cells.iter().product());
        for cz in 0..cells[2] {
            for cy in 0..cells[1] {
                for cx in 0..cells[0] {
                    let (i, j, k) = (cx * st, cy * st, cz * st);
                    connectivity.extend(local.iter().map(|&[a, b, c]| id(i + a, j + b, k + c)));
                    tags.push(tag(segments[0][cx], segments[1][cy], segments[2][cz]));
                }
            }
        }
        HexMesh { order, nodes, connectivity, tags, grid, cells }
    }

    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    pub fn n_elements(&self) -> usize {
        self.tags.len()
    }

    pub fn element(&self, e: usize) -> &[usize] {
        let n = self.order.nodes_per_cell(3);
        &self.connectivity[e * n..(e + 1) * n]
    }

    /// Node index at grid position (i, j, k).
    pub fn grid_node(&self, i: usize, j: usize, k: usize) -> usize {
        (k * self.grid[1] + j) * self.grid[0] + i
    }

    /// Nodes on one face of the domain, its lower axis fastest.
    pub fn face_nodes(&self, face: Face) -> Vec<usize> {
        let [gx, gy, gz] = self.grid;
        let (axis, at) = match face {
            Face::XMin => (0, 0),
            Face::XMax => (0, gx - 1),
            Face::YMin => (1, 0),
            Face::YMax => (1, gy - 1),
            Face::ZMin => (2, 0),
            Face::ZMax => (2, gz - 1),
        };
        let mut out = Vec::new();
        for k in 0..gz {
            for j in 0..gy {
                for i in 0..gx {
                    if [i, j, k][axis] == at {
                        out.push(self.grid_node(i, j, k));
                    }
                }
            }
        }
        out
    }

    /// Bounding box [xmin, xmax, ymin, ymax, zmin, zmax] of the reference configuration.
    pub fn bounds(&self) -> [f64; 6] {
        let mut b =
            [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
        for n in &self.nodes {
            for (d, &v) in n.iter().enumerate() {
                b[2 * d] = b[2 * d].min(v);
                b[2 * d + 1] = b[2 * d + 1].max(v);
            }
        }
        b
    }

    /// Smallest cell edge, for reporting mesh density and scaling tolerances.
    pub fn min_cell_size(&self) -> f64 {
        let st = self.order.step();
        let mut h = f64::INFINITY;
        for (d, &g) in self.grid.iter().enumerate() {
            for c in 0..(g - 1) / st {
                let mut ijk = [0, 0, 0];
                ijk[d] = c * st;
                let a = self.nodes[self.grid_node(ijk[0], ijk[1], ijk[2])][d];
                ijk[d] += st;
                let b = self.nodes[self.grid_node(ijk[0], ijk[1], ijk[2])][d];
                h = h.min((b - a).abs());
            }
        }
        h
    }
}

impl Grid<3> for HexMesh {
    fn order(&self) -> Order {
        self.order
    }
    fn points(&self) -> &[[f64; 3]] {
        &self.nodes
    }
    fn n_cells(&self) -> usize {
        self.n_elements()
    }
    fn cell(&self, e: usize) -> &[usize] {
        self.element(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// VTK's point index of node (i, j, k) of a Lagrange hexahedron of degree p (the rule
    /// of `vtkHigherOrderHexahedron::PointIndexFromIJK`, restated), against which the
    /// enumeration of [`Order::cell_grid`] is checked.
    fn vtk_hex_index(i: usize, j: usize, k: usize, p: usize) -> usize {
        let (ib, jb, kb) = (i == 0 || i == p, j == 0 || j == p, k == 0 || k == p);
        let nb = ib as usize + jb as usize + kb as usize;
        let corner = |i: usize, j: usize| match (i != 0, j != 0) {
            (false, false) => 0,
            (true, false) => 1,
            (true, true) => 2,
            (false, true) => 3,
        };
        if nb == 3 {
            return corner(i, j) + if k != 0 { 4 } else { 0 };
        }
        let e = p - 1;
        let mut off = 8;
        if nb == 2 {
            let top = if k != 0 { 4 * e } else { 0 };
            if !ib {
                return off + (i - 1) + if j != 0 { 2 * e } else { 0 } + top;
            }
            if !jb {
                return off + (j - 1) + if i != 0 { e } else { 3 * e } + top;
            }
            off += 8 * e;
            return off + (k - 1) + e * corner(i, j);
        }
        off += 12 * e;
        if nb == 1 {
            if ib {
                return off + (j - 1) + e * (k - 1) + if i != 0 { e * e } else { 0 };
            }
            off += 2 * e * e;
            if jb {
                return off + (i - 1) + e * (k - 1) + if j != 0 { e * e } else { 0 };
            }
            off += 2 * e * e;
            return off + (i - 1) + e * (j - 1) + if k != 0 { e * e } else { 0 };
        }
        off += 6 * e * e;
        off + (i - 1) + e * ((j - 1) + e * (k - 1))
    }

    #[test]
    fn hex_cell_grids_follow_the_vtk_lagrange_numbering() {
        for order in [Order::Linear, Order::Quadratic, Order::Cubic] {
            let g = order.cell_grid::<3>();
            assert_eq!(g.len(), order.nodes_per_cell(3));
            for (a, &[i, j, k]) in g.iter().enumerate() {
                assert_eq!(vtk_hex_index(i, j, k, order.step()), a, "{order:?} node ({i}, {j}, {k})");
            }
        }
        // The 2-D grids are the quadrilateral ones.
        let q: Vec<(usize, usize)> = Order::Cubic.cell_grid::<2>().iter().map(|&[i, j]| (i, j)).collect();
        assert_eq!(q, Order::Cubic.local_grid());
        // VTK's triquadratic hexahedron (type 29): node 20 is the centre of face x = 0,
        // 24 of face z = 0, 26 the body centre; 11 the midpoint of edge 3–0.
        let g = Order::Quadratic.cell_grid::<3>();
        assert_eq!((g[20], g[24], g[26], g[11]), ([0, 1, 1], [1, 1, 0], [1, 1, 1], [0, 1, 0]));
    }

    #[test]
    fn hex_mesh_blocks_faces_and_counts() {
        let x = Axis::from_widths(0.0, &[1.0, 2.0], &[1, 2]);
        let y = Axis::uniform(0.0, 0.5, 2);
        let z = Axis::from_widths(0.0, &[0.125, 0.25], &[1, 1]);
        let m = HexMesh::structured([&x, &y, &z], Order::Quadratic, |i, j, k| (100 * i + 10 * j + k) as u32);
        assert_eq!(m.cells, [3, 2, 2]);
        assert_eq!(m.grid, [7, 5, 5]);
        assert_eq!(m.n_elements(), 12);
        assert_eq!(m.tags[0], 0);
        assert_eq!(m.tags[1], 100);
        assert_eq!(m.tags[11], 101);
        let e = m.element(0);
        assert_eq!(m.nodes[e[6]], [1.0, 0.25, 0.125]);
        assert_eq!(m.nodes[e[26]], [0.5, 0.125, 0.0625]);
        assert_eq!(m.face_nodes(Face::XMax).len(), 25);
        assert!(m.face_nodes(Face::ZMax).iter().all(|&n| m.nodes[n][2] == 0.375));
        assert_eq!(m.face_nodes(Face::YMin).len(), 35);
        assert_eq!(m.bounds(), [0.0, 3.0, 0.0, 0.5, 0.0, 0.375]);
        assert_eq!(m.min_cell_size(), 0.125);
    }

    #[test]
    fn block_tags_and_counts() {
        let x = Axis::from_widths(0.0, &[1.0, 2.0], &[2, 4]);
        let y = Axis::from_widths(0.0, &[0.5, 0.5], &[1, 2]);
        let m = Mesh::structured(&x, &y, Order::Quadratic, |i, j| (10 * i + j) as u32);
        assert_eq!(m.cells, (6, 3));
        assert_eq!(m.grid, (13, 7));
        assert_eq!(m.n_elements(), 18);
        assert_eq!(m.tags[0], 0);
        assert_eq!(m.tags[5], 10);
        assert_eq!(m.tags[17], 11);
        let e = m.element(0);
        assert_eq!(m.nodes[e[2]], [0.5, 0.5]);
        assert_eq!(m.nodes[e[8]], [0.25, 0.25]);
        assert_eq!(m.side_nodes(Side::Right).len(), 7);
        assert_eq!(m.bounds(), [0.0, 3.0, 0.0, 1.0]);
    }

    /// The local node grids follow VTK's Lagrange quadrilateral numbering (the index rule of
    /// `vtkLagrangeQuadrilateral::PointIndexFromIJK`, restated here): corners, then the
    /// edges bottom, right, top, left each in increasing parameter, then the interior.
    #[test]
    fn local_grids_follow_the_vtk_lagrange_numbering() {
        let vtk = |i: usize, j: usize, p: usize| -> usize {
            let (ib, jb) = (i == 0 || i == p, j == 0 || j == p);
            if ib && jb {
                return match (i == 0, j == 0) {
                    (true, true) => 0,
                    (false, true) => 1,
                    (false, false) => 2,
                    (true, false) => 3,
                };
            }
            let e = p - 1;
            if !ib && !jb {
                return 4 + 4 * e + (i - 1) + e * (j - 1);
            }
            if !ib {
                return 4 + (i - 1) + if j == 0 { 0 } else { 2 * e };
            }
            4 + (j - 1) + if i == 0 { 3 * e } else { e }
        };
        for order in [Order::Linear, Order::Quadratic, Order::Cubic] {
            let grid = order.local_grid();
            assert_eq!(grid.len(), order.nodes_per_element());
            for (a, &(i, j)) in grid.iter().enumerate() {
                assert_eq!(vtk(i, j, order.step()), a, "{order:?} node ({i}, {j})");
            }
            // The boundary loop walks the cell's edge nodes counter-clockwise.
            let p = order.step();
            let walk: Vec<(usize, usize)> = (0..p)
                .map(|k| (k, 0))
                .chain((0..p).map(|k| (p, k)))
                .chain((0..p).map(|k| (p - k, p)))
                .chain((0..p).map(|k| (0, p - k)))
                .collect();
            let got: Vec<(usize, usize)> = order.boundary_loop().iter().map(|&a| grid[a]).collect();
            assert_eq!(got, walk, "{order:?}");
        }
    }

    /// The row interpolant reproduces fields the element spans exactly (cubic in y for Q16,
    /// quadratic for Q9, linear for Q4) at heights between node rows of an uneven layer mesh, and is the
    /// node itself on a row.
    #[test]
    fn row_interpolant_is_exact_for_the_element_space() {
        let x = Axis::uniform(0.0, 2.0, 2);
        let y = Axis::from_widths(0.0, &[0.3, 0.7], &[1, 2]);
        for (order, f) in [
            (Order::Cubic, (|y: f64| 1.0 + 2.0 * y - 3.0 * y * y + 5.0 * y * y * y) as fn(f64) -> f64),
            (Order::Quadratic, (|y: f64| 1.0 + 2.0 * y - 3.0 * y * y) as fn(f64) -> f64),
            (Order::Linear, (|y: f64| 0.5 - 4.0 * y) as fn(f64) -> f64),
        ] {
            let m = Mesh::structured(&x, &y, order, |_, _| 0);
            let field: Vec<f64> = m.nodes.iter().map(|p| f(p[1])).collect();
            for yq in [0.0, 0.1, 0.3, 0.5, 0.55, 0.99, 1.0] {
                let cols = m.row_interpolant(yq);
                assert_eq!(cols.len(), m.grid.0);
                for col in &cols {
                    let v: f64 = col.iter().map(|&(n, w)| w * field[n]).sum();
                    assert!((v - f(yq)).abs() < 1e-12, "{order:?} y = {yq}: {v} vs {}", f(yq));
                }
            }
            // On a node row: that row's node alone.
            let on = m.row_interpolant(0.3);
            assert_eq!(on[1].len(), 1);
            assert_eq!(m.nodes[on[1][0].0][1], 0.3);
        }
    }

    /// The point interpolant reproduces bicubic (Q16), biquadratic (Q9) and bilinear (Q4) fields at
    /// points inside cells of an uneven mesh.
    #[test]
    fn point_interpolant_is_exact_for_the_element_space() {
        let x = Axis::from_widths(0.0, &[0.4, 1.6], &[1, 3]);
        let y = Axis::from_widths(0.0, &[0.3, 0.7], &[1, 2]);
        for (order, f) in [
            (
                Order::Cubic,
                (|x: f64, y: f64| 1.0 + x * x * x * y - 3.0 * y * y * y * x * x + 0.5 * x * x * x * y * y * y)
                    as fn(f64, f64) -> f64,
            ),
            (
                Order::Quadratic,
                (|x: f64, y: f64| 1.0 + x * x * y - 3.0 * y * y * x + 0.5 * x * x * y * y) as fn(f64, f64) -> f64,
            ),
            (Order::Linear, (|x: f64, y: f64| 0.5 - 4.0 * y + 2.0 * x * y) as fn(f64, f64) -> f64),
        ] {
            let m = Mesh::structured(&x, &y, order, |_, _| 0);
            let field: Vec<f64> = m.nodes.iter().map(|p| f(p[0], p[1])).collect();
            for p in [[0.0, 0.0], [0.1, 0.2], [0.4, 0.55], [1.37, 0.99], [2.0, 1.0], [0.93, 0.3]] {
                let v: f64 = m.point_interpolant(p).iter().map(|&(n, w)| w * field[n]).sum();
                assert!((v - f(p[0], p[1])).abs() < 1e-12, "{order:?} at {p:?}: {v} vs {}", f(p[0], p[1]));
            }
        }
    }
}
