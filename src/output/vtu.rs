//! VTK XML unstructured-grid (`.vtu`) and collection (`.pvd`) writers.
//!
//! Data are written as ASCII with shortest round-trip float formatting: files stay
//! diffable and exact, and the meshes here are small enough that the size does not
//! matter. Everything is validated before the file is created, so a bad input never
//! leaves a file behind.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

use crate::fe::mesh::{Grid, HexMesh, Mesh, Order};

/// A named data array attached to points or cells, `components` values per entry.
pub struct Field<'a> {
    pub name: &'a str,
    pub components: usize,
    pub values: &'a [f64],
}

const VTK_QUAD: u8 = 9;
const VTK_BIQUADRATIC_QUAD: u8 = 28;
/// Arbitrary-order Lagrange quadrilateral; its node order is the one [`Mesh`] uses.
const VTK_LAGRANGE_QUADRILATERAL: u8 = 70;
const VTK_HEXAHEDRON: u8 = 12;
const VTK_TRIQUADRATIC_HEXAHEDRON: u8 = 29;
/// Arbitrary-order Lagrange hexahedron; its node order is the one [`HexMesh`] uses.
const VTK_LAGRANGE_HEXAHEDRON: u8 = 72;

fn invalid_input(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

fn invalid_data(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, msg)
}

/// Writes the mesh in its reference configuration with `displacement` (ux, uy per node)
/// as a 3-component "displacement" point array, so ParaView's Warp By Vector shows the
/// deformed shape. The element tag is always written as the Int32 cell array "tag".
pub fn write_vtu(
    path: &Path,
    mesh: &Mesh,
    displacement: &[f64],
    point_fields: &[Field],
    cell_fields: &[Field],
) -> io::Result<()> {
    check_mesh(mesh)?;
    let cell_type = match mesh.order {
        Order::Linear => VTK_QUAD,
        Order::Quadratic => VTK_BIQUADRATIC_QUAD,
        Order::Cubic => VTK_LAGRANGE_QUADRILATERAL,
    };
    write_grid(path, mesh, &mesh.tags, cell_type, displacement, point_fields, cell_fields)
}

/// [`write_vtu`] for a brick mesh: hexahedra as VTK's hexahedron (Q8), triquadratic
/// hexahedron (Q27) or Lagrange hexahedron (Q64), whose node orders are the one
/// [`HexMesh`] uses; `displacement` holds ux, uy, uz per node.
pub fn write_vtu_3d(
    path: &Path,
    mesh: &HexMesh,
    displacement: &[f64],
    point_fields: &[Field],
    cell_fields: &[Field],
) -> io::Result<()> {
    check_grid(mesh)?;
    let cell_type = match mesh.order {
        Order::Linear => VTK_HEXAHEDRON,
        Order::Quadratic => VTK_TRIQUADRATIC_HEXAHEDRON,
        Order::Cubic => VTK_LAGRANGE_HEXAHEDRON,
    };
    write_grid(path, mesh, &mesh.tags, cell_type, displacement, point_fields, cell_fields)
}

/// The writer of both dimensions: a 2-D mesh is written in the plane z = 0.
fn write_grid<const D: usize>(
    path: &Path,
    mesh: &impl Grid<D>,
    tags: &[u32],
    cell_type: u8,
    displacement: &[f64],
    point_fields: &[Field],
    cell_fields: &[Field],
) -> io::Result<()> {
    let (n_nodes, n_cells) = (mesh.points().len(), mesh.n_cells());
    let displacement_field = Field { name: "displacement", components: D, values: displacement };
    check_field(&displacement_field, n_nodes, "point")?;
    check_fields(point_fields, n_nodes, "point", "displacement")?;
    check_fields(cell_fields, n_cells, "cell", "tag")?;
    let tags: Vec<i32> = tags
        .iter()
        .map(|&t| {
            i32::try_from(t).map_err(|_| invalid_data(format!("element tag {t} does not fit the Int32 \"tag\" array")))
        })
        .collect::<io::Result<_>>()?;
    // Three components per point whatever D is: VTK's points and vectors are 3-D.
    let padded = |w: &mut BufWriter<File>, v: &[f64]| -> io::Result<()> {
        write_line(w, (0..3).map(|i| v.get(i).map_or_else(|| "0".to_string(), |x| Num(*x).to_string())))
    };

    write_atomically(path, |w| {
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(
            w,
            "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
        )?;
        writeln!(w, "  <UnstructuredGrid>")?;
        writeln!(w, "    <Piece NumberOfPoints=\"{n_nodes}\" NumberOfCells=\"{n_cells}\">")?;

        writeln!(w, "      <PointData Vectors=\"displacement\">")?;
        begin_array(w, "Float64", Some("displacement"), 3)?;
        for u in displacement.chunks_exact(D) {
            padded(w, u)?;
        }
        end_array(w)?;
        for f in point_fields {
            write_field(w, f)?;
        }
        writeln!(w, "      </PointData>")?;

        writeln!(w, "      <CellData>")?;
        begin_array(w, "Int32", Some("tag"), 1)?;
        write_rows(w, &tags, 12)?;
        end_array(w)?;
        for f in cell_fields {
            write_field(w, f)?;
        }
        writeln!(w, "      </CellData>")?;

        writeln!(w, "      <Points>")?;
        begin_array(w, "Float64", Some("Points"), 3)?;
        for p in mesh.points() {
            padded(w, p)?;
        }
        end_array(w)?;
        writeln!(w, "      </Points>")?;

        let npe = mesh.order().nodes_per_cell(D);
        writeln!(w, "      <Cells>")?;
        begin_array(w, "Int64", Some("connectivity"), 1)?;
        for e in 0..n_cells {
            write_line(w, mesh.cell(e).iter())?;
        }
        end_array(w)?;
        begin_array(w, "Int64", Some("offsets"), 1)?;
        let offsets: Vec<usize> = (1..=n_cells).map(|e| e * npe).collect();
        write_rows(w, &offsets, 12)?;
        end_array(w)?;
        begin_array(w, "UInt8", Some("types"), 1)?;
        write_rows(w, &vec![cell_type; n_cells], 24)?;
        end_array(w)?;
        writeln!(w, "      </Cells>")?;

        writeln!(w, "    </Piece>")?;
        writeln!(w, "  </UnstructuredGrid>")?;
        writeln!(w, "</VTKFile>")
    })
}

/// Writes a `.pvd` collection: one entry per (time value, vtu file name relative to the
/// pvd). ParaView orders the steps by time value, so a series that is not monotone in
/// its physical parameter (heating then cooling) should pass a step counter instead.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> io::Result<()> {
    for (t, file) in entries {
        if !t.is_finite() {
            return Err(invalid_data(format!("pvd entry {file:?} has non-finite time {t}")));
        }
    }
    write_atomically(path, |w| {
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(w, "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">")?;
        writeln!(w, "  <Collection>")?;
        for (t, file) in entries {
            writeln!(
                w,
                "    <DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{}\"/>",
                Num(*t),
                escape_attr(file)
            )?;
        }
        writeln!(w, "  </Collection>")?;
        writeln!(w, "</VTKFile>")
    })
}

/// Runs `body` on a buffered temporary sibling of `path` and renames it into place only
/// if everything, including the final flush, succeeded.
fn write_atomically(path: &Path, body: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>) -> io::Result<()> {
    let ext = path.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = crate::atomic::temp_sibling(path, &ext)?;
    crate::atomic::replace(path, &tmp, false, |tmp| {
        let mut w = BufWriter::new(File::create(tmp)?);
        body(&mut w)?;
        w.into_inner().map_err(io::IntoInnerError::into_error)?;
        Ok(())
    })
}

/// [`check_mesh`] for a grid of any dimension.
fn check_grid<const D: usize>(mesh: &impl Grid<D>) -> io::Result<()> {
    let n_nodes = mesh.points().len();
    for e in 0..mesh.n_cells() {
        if let Some(&bad) = mesh.cell(e).iter().find(|&&n| n >= n_nodes) {
            return Err(invalid_input(format!(
                "mesh connectivity refers to node {bad} but the mesh has {n_nodes} nodes"
            )));
        }
    }
    if let Some(i) = mesh.points().iter().position(|p| p.iter().any(|v| !v.is_finite())) {
        return Err(invalid_data(format!("mesh node {i} has non-finite coordinates {:?}", mesh.points()[i])));
    }
    Ok(())
}

fn check_mesh(mesh: &Mesh) -> io::Result<()> {
    let npe = mesh.order.nodes_per_element();
    let n_cells = mesh.n_elements();
    if mesh.connectivity.len() != npe * n_cells {
        return Err(invalid_input(format!(
            "mesh connectivity has {} entries, expected {npe} × {n_cells} elements",
            mesh.connectivity.len()
        )));
    }
    if let Some(&bad) = mesh.connectivity.iter().find(|&&n| n >= mesh.n_nodes()) {
        return Err(invalid_input(format!(
            "mesh connectivity refers to node {bad} but the mesh has {} nodes",
            mesh.n_nodes()
        )));
    }
    if let Some(i) = mesh.nodes.iter().position(|p| !p[0].is_finite() || !p[1].is_finite()) {
        return Err(invalid_data(format!("mesh node {i} has non-finite coordinates {:?}", mesh.nodes[i])));
    }
    Ok(())
}

fn check_field(f: &Field, count: usize, kind: &str) -> io::Result<()> {
    if f.name.is_empty() {
        return Err(invalid_input(format!("{kind} field with an empty name")));
    }
    if f.components == 0 {
        return Err(invalid_input(format!("{kind} field {:?} has zero components", f.name)));
    }
    let expected = f.components.checked_mul(count);
    if expected != Some(f.values.len()) {
        return Err(invalid_input(format!(
            "{kind} field {:?} has {} values, expected {} components × {count} {kind}s",
            f.name,
            f.values.len(),
            f.components
        )));
    }
    if let Some(i) = f.values.iter().position(|v| !v.is_finite()) {
        return Err(invalid_data(format!(
            "{kind} field {:?} has non-finite value {} at {kind} {} (component {})",
            f.name,
            f.values[i],
            i / f.components,
            i % f.components
        )));
    }
    Ok(())
}

/// Validates user fields; names must be unique per data kind (ParaView would show only
/// one of two equal names), including the array the writer adds itself.
fn check_fields(fields: &[Field], count: usize, kind: &str, reserved: &str) -> io::Result<()> {
    for (i, f) in fields.iter().enumerate() {
        check_field(f, count, kind)?;
        if f.name == reserved || fields[..i].iter().any(|g| g.name == f.name) {
            return Err(invalid_input(format!("duplicate {kind} field name {:?}", f.name)));
        }
    }
    Ok(())
}

fn begin_array(w: &mut impl Write, ty: &str, name: Option<&str>, components: usize) -> io::Result<()> {
    write!(w, "        <DataArray type=\"{ty}\"")?;
    if let Some(name) = name {
        write!(w, " Name=\"{}\"", escape_attr(name))?;
    }
    if components != 1 {
        write!(w, " NumberOfComponents=\"{components}\"")?;
    }
    writeln!(w, " format=\"ascii\">")
}

fn end_array(w: &mut impl Write) -> io::Result<()> {
    writeln!(w, "        </DataArray>")
}

fn write_field(w: &mut impl Write, f: &Field) -> io::Result<()> {
    begin_array(w, "Float64", Some(f.name), f.components)?;
    let per_line = if f.components == 1 { 6 } else { f.components };
    for row in f.values.chunks(per_line) {
        write_line(w, row.iter().map(|&v| Num(v)))?;
    }
    end_array(w)
}

fn write_rows<T: std::fmt::Display>(w: &mut impl Write, values: &[T], per_line: usize) -> io::Result<()> {
    for row in values.chunks(per_line.max(1)) {
        write_line(w, row.iter())?;
    }
    Ok(())
}

fn write_line<T: std::fmt::Display>(w: &mut impl Write, items: impl Iterator<Item = T>) -> io::Result<()> {
    for (i, v) in items.enumerate() {
        if i > 0 {
            w.write_all(b" ")?;
        }
        write!(w, "{v}")?;
    }
    w.write_all(b"\n")
}

/// Shortest round-trip formatting; exponent form outside a moderate range because
/// Rust's plain `Display` would spell 1e300 with 300 digits.
struct Num(f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || (1e-5..1e15).contains(&a) { write!(f, "{}", self.0) } else { write!(f, "{:e}", self.0) }
    }
}

fn escape_attr(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::mesh::Axis;
    use std::path::PathBuf;

    fn test_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("morphgen-vtu-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn mesh(order: Order) -> Mesh {
        let x = Axis::from_widths(0.0, &[1.0, 2.0], &[1, 2]);
        let y = Axis::uniform(0.0, 0.5, 2);
        Mesh::structured(&x, &y, order, |i, _| 7 + i as u32)
    }

    /// Attribute `name` of the first tag that starts with `tag_start`.
    fn attr(xml: &str, tag_start: &str, name: &str) -> String {
        let tag = &xml[xml.find(tag_start).unwrap()..];
        let tag = &tag[..tag.find('>').unwrap()];
        let key = format!("{name}=\"");
        let v = &tag[tag.find(&key).unwrap() + key.len()..];
        v[..v.find('"').unwrap()].to_string()
    }

    /// Numbers inside the DataArray called `name`, and its NumberOfComponents.
    fn array(xml: &str, name: &str) -> (Vec<f64>, usize) {
        let start = "<DataArray type=";
        let mut rest = xml;
        loop {
            let i = rest.find(start).unwrap_or_else(|| panic!("no array {name}"));
            rest = &rest[i..];
            let head_end = rest.find('>').unwrap();
            let head = &rest[..=head_end];
            if head.contains(&format!("Name=\"{name}\"")) {
                let comps = head
                    .find("NumberOfComponents=\"")
                    .map(|_| attr(head, "<DataArray", "NumberOfComponents").parse().unwrap())
                    .unwrap_or(1);
                let body = &rest[head_end + 1..rest.find("</DataArray>").unwrap()];
                let vals = body.split_whitespace().map(|t| t.parse::<f64>().unwrap()).collect();
                return (vals, comps);
            }
            rest = &rest[head_end..];
        }
    }

    fn check_written(path: &Path, m: &Mesh, cell_type: f64) -> String {
        let xml = std::fs::read_to_string(path).unwrap();
        assert!(xml.starts_with("<?xml"));
        assert!(xml.trim_end().ends_with("</VTKFile>"));
        assert_eq!(attr(&xml, "<Piece", "NumberOfPoints"), m.n_nodes().to_string());
        assert_eq!(attr(&xml, "<Piece", "NumberOfCells"), m.n_elements().to_string());
        let npe = m.order.nodes_per_element();
        let (offsets, _) = array(&xml, "offsets");
        let expected: Vec<f64> = (1..=m.n_elements()).map(|e| (e * npe) as f64).collect();
        assert_eq!(offsets, expected);
        let (types, _) = array(&xml, "types");
        assert_eq!(types, vec![cell_type; m.n_elements()]);
        let (conn, _) = array(&xml, "connectivity");
        assert_eq!(conn, m.connectivity.iter().map(|&c| c as f64).collect::<Vec<_>>());
        let (pts, pc) = array(&xml, "Points");
        assert_eq!(pc, 3);
        for (p, n) in pts.chunks(3).zip(&m.nodes) {
            assert_eq!(p, &[n[0], n[1], 0.0]);
        }
        let (tags, _) = array(&xml, "tag");
        assert_eq!(tags, m.tags.iter().map(|&t| t as f64).collect::<Vec<_>>());
        xml
    }

    fn displacement(m: &Mesh) -> Vec<f64> {
        m.nodes.iter().flat_map(|p| [0.1 * p[0], -1.0e-20 * p[1]]).collect()
    }

    #[test]
    fn q4_round_trip() {
        let dir = test_dir("q4");
        let m = mesh(Order::Linear);
        let u = displacement(&m);
        let temp: Vec<f64> = (0..m.n_nodes()).map(|i| i as f64 * 0.5).collect();
        let stress: Vec<f64> = (0..3 * m.n_elements()).map(|i| 1e300 * i as f64).collect();
        let path = dir.join("q4.vtu");
        write_vtu(
            &path,
            &m,
            &u,
            &[Field { name: "temperature", components: 1, values: &temp }],
            &[Field { name: "stress <xx,yy,xy>", components: 3, values: &stress }],
        )
        .unwrap();
        let xml = check_written(&path, &m, 9.0);
        let (d, dc) = array(&xml, "displacement");
        assert_eq!(dc, 3);
        for (got, want) in d.chunks(3).zip(u.chunks(2)) {
            assert_eq!(got, &[want[0], want[1], 0.0]);
        }
        assert_eq!(array(&xml, "temperature").0, temp);
        let (s, sc) = array(&xml, "stress &lt;xx,yy,xy&gt;");
        assert_eq!((s, sc), (stress, 3));
        // Only the final file remains: the temporary one was renamed.
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        python_check(&path, m.n_nodes(), m.n_elements());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn q9_round_trip() {
        let dir = test_dir("q9");
        let m = mesh(Order::Quadratic);
        assert_eq!(m.order.nodes_per_element(), 9);
        let path = dir.join("q9.vtu");
        write_vtu(&path, &m, &displacement(&m), &[], &[]).unwrap();
        check_written(&path, &m, 28.0);
        python_check(&path, m.n_nodes(), m.n_elements());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn q16_round_trip() {
        let dir = test_dir("q16");
        let m = mesh(Order::Cubic);
        assert_eq!(m.order.nodes_per_element(), 16);
        let path = dir.join("q16.vtu");
        write_vtu(&path, &m, &displacement(&m), &[], &[]).unwrap();
        check_written(&path, &m, 70.0);
        python_check(&path, m.n_nodes(), m.n_elements());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_fields_are_rejected_without_leaving_files() {
        let dir = test_dir("bad");
        let m = mesh(Order::Linear);
        let u = displacement(&m);
        let path = dir.join("bad.vtu");

        let err = write_vtu(&path, &m, &u[1..], &[], &[]).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        assert!(err.to_string().contains("displacement"));

        let short = vec![0.0; m.n_elements() - 1];
        let err = write_vtu(&path, &m, &u, &[], &[Field { name: "phi", components: 1, values: &short }]).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        assert!(err.to_string().contains("phi"));

        let mut nan = vec![0.0; 2 * m.n_nodes()];
        nan[5] = f64::NAN;
        let err = write_vtu(&path, &m, &u, &[Field { name: "grad", components: 2, values: &nan }], &[]).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidData);
        assert!(err.to_string().contains("grad"), "{err}");

        let mut u_inf = u.clone();
        u_inf[0] = f64::INFINITY;
        let err = write_vtu(&path, &m, &u_inf, &[], &[]).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidData);
        assert!(err.to_string().contains("displacement"));

        let cells = vec![1.0; m.n_elements()];
        let dup = [Field { name: "tag", components: 1, values: &cells }];
        let err = write_vtu(&path, &m, &u, &[], &dup).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);

        let err = write_pvd(&dir.join("s.pvd"), &[(f64::NAN, "a.vtu".into())]).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidData);

        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "no file may be left behind");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn pvd_lists_entries() {
        let dir = test_dir("pvd");
        let path = dir.join("series.pvd");
        let entries = vec![(20.0, "step_000.vtu".to_string()), (87.5, "step \"1\".vtu".to_string())];
        write_pvd(&path, &entries).unwrap();
        let xml = std::fs::read_to_string(&path).unwrap();
        assert!(xml.contains("type=\"Collection\""));
        assert_eq!(xml.matches("<DataSet ").count(), 2);
        assert!(xml.contains("timestep=\"87.5\" group=\"\" part=\"0\" file=\"step &quot;1&quot;.vtu\""));
        if python_available() {
            let script = "import sys, xml.etree.ElementTree as ET\n\
                          ds = ET.parse(sys.argv[1]).getroot().find('Collection').findall('DataSet')\n\
                          assert [d.get('file') for d in ds] == ['step_000.vtu', 'step \"1\".vtu'], ds\n\
                          assert float(ds[1].get('timestep')) == 87.5\n";
            run_python(script, &path);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn number_format_round_trips() {
        for v in [0.0, -0.0, 1.0, 0.1 + 0.2, 1e-7, -3.5e-300, 1e300, f64::MAX, f64::MIN_POSITIVE, 123456.789] {
            let s = Num(v).to_string();
            assert!(s.len() < 30, "{s}");
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{s}");
        }
    }

    fn python_available() -> bool {
        std::process::Command::new("python3")
            .args(["-c", "import xml.etree.ElementTree"])
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false)
    }

    fn run_python(script: &str, path: &Path) {
        let out = std::process::Command::new("python3").arg("-c").arg(script).arg(path).output().unwrap();
        assert!(out.status.success(), "python check failed: {}", String::from_utf8_lossy(&out.stderr));
    }

    /// An independent XML parser catches malformed markup the string checks above miss.
    fn python_check(path: &Path, n_points: usize, n_cells: usize) {
        if !python_available() {
            eprintln!("python3 with xml.etree not available; skipping the XML parser check");
            return;
        }
        let script = format!(
            "import sys, xml.etree.ElementTree as ET\n\
             root = ET.parse(sys.argv[1]).getroot()\n\
             assert root.get('type') == 'UnstructuredGrid'\n\
             piece = root.find('UnstructuredGrid/Piece')\n\
             np, nc = int(piece.get('NumberOfPoints')), int(piece.get('NumberOfCells'))\n\
             assert (np, nc) == ({n_points}, {n_cells}), (np, nc)\n\
             def arr(parent, name):\n\
             \x20   for a in piece.find(parent).findall('DataArray'):\n\
             \x20       if a.get('Name') == name:\n\
             \x20           return [float(t) for t in a.text.split()], int(a.get('NumberOfComponents', '1'))\n\
             \x20   raise KeyError(name)\n\
             pts, c = arr('Points', 'Points'); assert c == 3 and len(pts) == 3 * np\n\
             d, c = arr('PointData', 'displacement'); assert c == 3 and len(d) == 3 * np\n\
             t, c = arr('CellData', 'tag'); assert len(t) == nc\n\
             off, _ = arr('Cells', 'offsets'); conn, _ = arr('Cells', 'connectivity')\n\
             assert len(off) == nc and off[-1] == len(conn)\n\
             assert all(0 <= i < np for i in conn)\n\
             ty, _ = arr('Cells', 'types'); assert len(ty) == nc\n"
        );
        run_python(&script, path);
    }
}
