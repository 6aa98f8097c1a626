//! # grasp-py
//!
//! Python bindings of the toolkit (`import dexgrasp`): grasp quality batched over numpy arrays
//! (Qµ, Q̃µ, force closure, the critical friction coefficient), meshes and Paper B's multilevel
//! contact optimisation, URDF hands (forward kinematics, fingertips) and Gaussian mixtures
//! (Paper D's EM with BIC selection, sampling, regression). Every Rust error
//! becomes a `dexgrasp.DexgraspError` (a `ValueError`) carrying the Rust message; long calls
//! release the interpreter (`Python::detach`) and run on rayon's threads.
//!
//! Build and install: `pip install maturin && maturin build --release -m
//! crates/grasp-py/Cargo.toml && pip install target/wheels/dexgrasp-*.whl` (abi3: one wheel for
//! CPython ≥ 3.9). Type stubs are in `python/dexgrasp/__init__.pyi`.

use grasp_wrench::critical::MuGrid;
use grasp_wrench::{Evaluator, Grasp, Point3, QualityParams, Vector3};
use numpy::ndarray::{Array2, ArrayView3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rand::SeedableRng;
use rayon::prelude::*;
use std::path::Path;

create_exception!(
    _dexgrasp,
    DexgraspError,
    PyValueError,
    "An error of the dexgrasp toolkit (bad input, unreadable file, unreachable request)."
);

/// Vertices, faces and the loader's warnings.
type MeshArrays<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<u32>>,
    Vec<String>,
);

/// Two `(n, 3)` arrays.
type Pair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// Conditional means `(m, k)` and covariances `(m, k, k)`.
type Regression<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, numpy::PyArray3<f64>>);

fn err(e: impl std::fmt::Display) -> PyErr {
    DexgraspError::new_err(e.to_string())
}

/// Grasps from `(G, m, 3)` contact and normal arrays and an optional `(G, 3)` centre of mass.
fn grasps(
    contacts: ArrayView3<'_, f64>,
    normals: ArrayView3<'_, f64>,
    com: Option<numpy::ndarray::ArrayView2<'_, f64>>,
) -> PyResult<Vec<Grasp>> {
    let (g, m, d) = contacts.dim();
    if d != 3 || normals.dim() != (g, m, 3) {
        return Err(err(format!(
            "contacts and normals must both have shape (grasps, contacts, 3); got {:?} and {:?}",
            contacts.shape(),
            normals.shape()
        )));
    }
    if let Some(c) = &com
        && c.dim() != (g, 3)
    {
        return Err(err(format!(
            "com must have shape (grasps, 3) = ({g}, 3); got {:?}",
            c.shape()
        )));
    }
    Ok((0..g)
        .map(|i| {
            let pos: Vec<Point3> = (0..m)
                .map(|k| {
                    Point3::new(
                        contacts[[i, k, 0]],
                        contacts[[i, k, 1]],
                        contacts[[i, k, 2]],
                    )
                })
                .collect();
            let nrm: Vec<Vector3> = (0..m)
                .map(|k| Vector3::new(normals[[i, k, 0]], normals[[i, k, 1]], normals[[i, k, 2]]))
                .collect();
            let c = com.as_ref().map_or(Point3::origin(), |c| {
                Point3::new(c[[i, 0]], c[[i, 1]], c[[i, 2]])
            });
            Grasp::from_points(&pos, &nrm, c)
        })
        .collect())
}

/// `f` on every grasp of the `(G, m, 3)` arrays (one `Evaluator` per rayon worker, without the
/// interpreter lock), results in grasp order.
fn per_grasp<T: Send>(
    py: Python<'_>,
    contacts: &PyReadonlyArray3<'_, f64>,
    normals: &PyReadonlyArray3<'_, f64>,
    com: &Option<PyReadonlyArray2<'_, f64>>,
    f: impl Fn(&mut Evaluator, &Grasp) -> Result<T, grasp_wrench::WrenchError> + Sync + Send,
) -> PyResult<Vec<T>> {
    let gs = grasps(
        contacts.as_array(),
        normals.as_array(),
        com.as_ref().map(|c| c.as_array()),
    )?;
    py.detach(|| {
        gs.par_iter()
            .map_init(Evaluator::new, &f)
            .collect::<Result<Vec<T>, _>>()
    })
    .map_err(err)
}

/// Sets `d[key]` to the 1-D array of `f` over `rows`.
fn column<'py, R, T: numpy::Element>(
    d: &Bound<'py, PyDict>,
    key: &str,
    rows: &[R],
    f: impl Fn(&R) -> T,
) -> PyResult<()> {
    d.set_item(
        key,
        rows.iter().map(f).collect::<Vec<T>>().into_pyarray(d.py()),
    )
}

/// Qµ, the signed Q̃µ and strict force closure of `G` grasps (`contacts`, inward `normals`:
/// arrays of shape `(G, m, 3)`; `com`: `(G, 3)`, the origin if omitted). Returns a dict of
/// arrays `q`, `q_signed`, `force_closure`, `rank`. Parallel, without the interpreter lock.
#[pyfunction]
#[pyo3(signature = (contacts, normals, com=None, mu=0.5, edges=8, torque_scale=1.0))]
fn quality<'py>(
    py: Python<'py>,
    contacts: PyReadonlyArray3<'py, f64>,
    normals: PyReadonlyArray3<'py, f64>,
    com: Option<PyReadonlyArray2<'py, f64>>,
    mu: f64,
    edges: usize,
    torque_scale: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let params = QualityParams {
        mu,
        edges,
        torque_scale,
    };
    params.validate().map_err(err)?;
    let out = per_grasp(py, &contacts, &normals, &com, |ev, g| {
        let r = ev.analyse(g, &params)?;
        Ok((r.q, r.q_signed, r.closure.is_force_closed(), r.rank as u32))
    })?;
    let d = PyDict::new(py);
    column(&d, "q", &out, |o| o.0)?;
    column(&d, "q_signed", &out, |o| o.1)?;
    column(&d, "force_closure", &out, |o| o.2)?;
    column(&d, "rank", &out, |o| o.3)?;
    Ok(d)
}

/// Paper A's friction sensitivity and score of `G` grasps: `Qµ` at `mu`, `Sⁿ_{a,b}` (A Def. 3.1,
/// the average slope of Q over µ ∈ [a, b] on `n` sub-intervals from the first µ with Q > 0) and
/// `Φ = Qµ / S` (0 when Qµ = 0, +inf when Qµ > 0 and S = 0). Arrays as in `quality`; returns a
/// dict of arrays `q`, `s`, `phi`. Parallel, without the interpreter lock.
#[pyfunction]
#[pyo3(signature = (contacts, normals, com=None, mu=0.6, a=0.2, b=1.0, n=20, edges=8, torque_scale=1.0))]
#[allow(clippy::too_many_arguments)]
fn sensitivity<'py>(
    py: Python<'py>,
    contacts: PyReadonlyArray3<'py, f64>,
    normals: PyReadonlyArray3<'py, f64>,
    com: Option<PyReadonlyArray2<'py, f64>>,
    mu: f64,
    a: f64,
    b: f64,
    n: usize,
    edges: usize,
    torque_scale: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let params = QualityParams {
        mu,
        edges,
        torque_scale,
    };
    params.validate().map_err(err)?;
    let sp = grasp_wrench::sensitivity::SensitivityParams { a, b, n };
    sp.validate().map_err(err)?;
    let out = per_grasp(py, &contacts, &normals, &com, |ev, g| {
        ev.phi(g, &params, &sp)
    })?;
    let d = PyDict::new(py);
    column(&d, "q", &out, |o| o.0)?;
    column(&d, "s", &out, |o| o.1)?;
    column(&d, "phi", &out, |o| o.2)?;
    Ok(d)
}

/// The least friction coefficient on the grid `0, step, 2·step, … ≤ max` at which each grasp is
/// strictly force-closed (`nan` when none is). Arrays as in `quality`.
#[pyfunction]
#[pyo3(signature = (contacts, normals, com=None, step=0.01, max=1.0, edges=8))]
fn critical_mu<'py>(
    py: Python<'py>,
    contacts: PyReadonlyArray3<'py, f64>,
    normals: PyReadonlyArray3<'py, f64>,
    com: Option<PyReadonlyArray2<'py, f64>>,
    step: f64,
    max: f64,
    edges: usize,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let grid = MuGrid::new(step, max).map_err(err)?;
    let params = QualityParams {
        edges,
        ..Default::default()
    };
    let out = per_grasp(py, &contacts, &normals, &com, |ev, g| {
        let c = ev.critical_mu(g, &params, &grid)?;
        Ok(c.strict.map_or(f64::NAN, |i| grid.mu(i)))
    })?;
    Ok(out.into_pyarray(py))
}

/// A mesh file's vertices `(V, 3)` in its own frame and units and faces `(F, 3)`, after the
/// loader's repairs (welding, degenerate faces, orientation). Returns `(vertices, faces,
/// warnings)`.
#[pyfunction]
fn load_mesh<'py>(py: Python<'py>, path: &str) -> PyResult<MeshArrays<'py>> {
    let (mesh, warnings) = grasp_mesh::Mesh::load(Path::new(path)).map_err(err)?;
    let t = mesh.transform();
    let v = mesh.vertices();
    let verts = Array2::from_shape_fn((v.len(), 3), |(i, k)| t.to_input(&v[i])[k]);
    let f = mesh.faces();
    let faces = Array2::from_shape_fn((f.len(), 3), |(i, k)| f[i][k]);
    Ok((
        verts.into_pyarray(py),
        faces.into_pyarray(py),
        warnings.iter().map(|w| w.to_string()).collect(),
    ))
}

/// Paper B's multilevel contact optimisation on a mesh file: `runs` random initialisations
/// (seeded), the best by θ. Returns a dict with `contacts` and inward `normals` `(m, 3)` in the
/// mesh's frame and units, `faces`, and `q`, `reach`, `theta` in the paper's normalised frame.
#[pyfunction]
#[pyo3(signature = (path, contacts=3, reach=0.5, mu=1.0, levels=4, top_faces=100, runs=1, seed=0))]
#[allow(clippy::too_many_arguments)]
fn plan_mesh<'py>(
    py: Python<'py>,
    path: &str,
    contacts: usize,
    reach: f64,
    mu: f64,
    levels: usize,
    top_faces: usize,
    runs: usize,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    use grasp_mesh::optimize::random_faces;
    use grasp_mesh::{Hierarchy, HierarchyParams, PlanParams, multilevel};
    if runs == 0 {
        return Err(err("runs must be at least 1"));
    }
    let params = PlanParams {
        contacts,
        reach,
        mu,
        neighbourhood: grasp_mesh::Neighbourhood::Adaptive,
        ..Default::default()
    };
    params.validate().map_err(err)?;
    let best = py.detach(|| -> Result<grasp_mesh::PlanResult, String> {
        let (mesh, _) = grasp_mesh::Mesh::load(Path::new(path)).map_err(|e| e.to_string())?;
        let h = Hierarchy::build(
            &mesh,
            &HierarchyParams {
                top_faces,
                coarsenings: levels,
            },
        )
        .map_err(|e| e.to_string())?;
        let top = h.level(h.len() - 1);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut best: Option<grasp_mesh::PlanResult> = None;
        for _ in 0..runs {
            let init = random_faces(top, contacts, &mut rng);
            let r = multilevel(&h, &init, &params).map_err(|e| e.to_string())?;
            if best.as_ref().is_none_or(|b| r.theta > b.theta) {
                best = Some(r);
            }
        }
        best.ok_or_else(|| "no run".to_string())
    });
    let best = best.map_err(err)?;
    let to2 = |v: &[[f64; 3]]| Array2::from_shape_fn((v.len(), 3), |(i, k)| v[i][k]);
    let d = PyDict::new(py);
    d.set_item("contacts", to2(&best.contacts).into_pyarray(py))?;
    d.set_item("normals", to2(&best.normals).into_pyarray(py))?;
    d.set_item("faces", best.faces.clone())?;
    d.set_item("q", best.q)?;
    d.set_item("reach", best.reach)?;
    d.set_item("theta", best.theta)?;
    Ok(d)
}

/// A URDF hand with its RON description (fingertip pads, grasp fingers, couplings).
#[pyclass(frozen)]
struct Hand {
    inner: hand_kin::Hand,
}

#[pymethods]
impl Hand {
    #[new]
    fn new(urdf: &str, description: &str) -> PyResult<Self> {
        Ok(Self {
            inner: hand_kin::Hand::load(Path::new(urdf), Path::new(description)).map_err(err)?,
        })
    }

    /// The actuated DOFs' names, in joint-vector order.
    #[getter]
    fn dof_names(&self) -> Vec<String> {
        self.inner
            .kin()
            .dofs()
            .iter()
            .map(|d| d.name.clone())
            .collect()
    }

    /// Lower and upper joint limits, arrays of length `dof_count`.
    #[getter]
    fn limits<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let d = self.inner.kin().dofs();
        (
            d.iter()
                .map(|d| d.lower)
                .collect::<Vec<_>>()
                .into_pyarray(py),
            d.iter()
                .map(|d| d.upper)
                .collect::<Vec<_>>()
                .into_pyarray(py),
        )
    }

    /// The fingertips' names, in the description's order.
    #[getter]
    fn fingertip_names(&self) -> Vec<String> {
        self.inner.tips().iter().map(|t| t.name.clone()).collect()
    }

    /// Every link's pose for joint vector `q`: a dict link name → 4×4 homogeneous matrix (the
    /// hand's root frame).
    fn forward<'py>(&self, py: Python<'py>, q: Vec<f64>) -> PyResult<Bound<'py, PyDict>> {
        let mut ws = self.inner.workspace();
        self.inner.forward(&q, &mut ws).map_err(err)?;
        let d = PyDict::new(py);
        for (name, iso) in self.inner.kin().links().iter().zip(&ws.links) {
            let m = iso.to_homogeneous();
            let a = Array2::from_shape_fn((4, 4), |(i, j)| m[(i, j)]);
            d.set_item(name, a.into_pyarray(py))?;
        }
        Ok(d)
    }

    /// Fingertip pad positions and outward pad normals for joint vector `q`: two `(n, 3)`
    /// arrays.
    fn fingertips<'py>(&self, py: Python<'py>, q: Vec<f64>) -> PyResult<Pair<'py>> {
        let mut ws = self.inner.workspace();
        self.inner.forward(&q, &mut ws).map_err(err)?;
        let n = self.inner.tips().len();
        let poses: Vec<_> = (0..n).map(|t| self.inner.tip(t, &ws)).collect();
        let p = Array2::from_shape_fn((n, 3), |(i, k)| poses[i].position[k]);
        let nn = Array2::from_shape_fn((n, 3), |(i, k)| poses[i].normal[k]);
        Ok((p.into_pyarray(py), nn.into_pyarray(py)))
    }

    /// Positional Jacobian `∂p/∂q` of fingertip `tip` (index or name) at joint vector `q`:
    /// a `(3, dof)` array, coupled and mimic joints folded into the actuated DOFs.
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        q: Vec<f64>,
        tip: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.tip_jacobian(py, q, tip, false)
    }

    /// Jacobian `∂n/∂q` of fingertip `tip`'s pad normal at `q`: a `(3, dof)` array.
    fn normal_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: Vec<f64>,
        tip: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.tip_jacobian(py, q, tip, true)
    }

    fn __repr__(&self) -> String {
        format!(
            "Hand({:?}, {} DOFs, {} fingertips)",
            self.inner.desc().name,
            self.inner.dof_count(),
            self.inner.tips().len()
        )
    }
}

impl Hand {
    /// A fingertip given by index or name.
    fn tip_index(&self, tip: &Bound<'_, PyAny>) -> PyResult<usize> {
        let tips = self.inner.tips();
        if let Ok(i) = tip.extract::<usize>() {
            return if i < tips.len() {
                Ok(i)
            } else {
                Err(err(format!(
                    "fingertip {i} does not exist: the hand has {}",
                    tips.len()
                )))
            };
        }
        let name: String = tip
            .extract()
            .map_err(|_| err("tip must be a fingertip index or name"))?;
        tips.iter().position(|t| t.name == name).ok_or_else(|| {
            err(format!(
                "no fingertip named {name:?}; the hand has {:?}",
                tips.iter().map(|t| &t.name).collect::<Vec<_>>()
            ))
        })
    }

    fn tip_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: Vec<f64>,
        tip: &Bound<'py, PyAny>,
        normal: bool,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let t = self.tip_index(tip)?;
        let mut ws = self.inner.workspace();
        self.inner.forward(&q, &mut ws).map_err(err)?;
        let mut j = hand_kin::hand::Jacobian::zeros();
        if normal {
            self.inner.normal_jacobian(t, &ws, &mut j);
        } else {
            self.inner.jacobian(t, &ws, &mut j);
        }
        let n = self.inner.dof_count();
        Ok(Array2::from_shape_fn((3, n), |(r, c)| j[(r, c)]).into_pyarray(py))
    }
}

/// A cloud's fingertip space `Φ` (Paper E §3.1): the contact units a fingertip of radius
/// `radius` can use, with outward normals and penalties.
#[pyclass(frozen)]
struct FingertipSpace {
    inner: hfts::FingertipSpace,
}

/// `(n, 3)` rows as vectors, every entry finite.
fn rows3(a: &PyReadonlyArray2<'_, f64>, what: &str) -> PyResult<Vec<Vector3>> {
    let a = a.as_array();
    if a.ncols() != 3 {
        return Err(err(format!(
            "{what} must have shape (n, 3); got {:?}",
            a.shape()
        )));
    }
    Ok(a.rows()
        .into_iter()
        .map(|r| Vector3::new(r[0], r[1], r[2]))
        .collect())
}

fn unit_params(
    radius: f64,
    criterion: &str,
    threshold: Option<f64>,
    subsample: f64,
) -> PyResult<hfts::UnitParams> {
    let criterion = match (criterion, threshold) {
        ("curvature", None) => hfts::units::Criterion::CURVATURE,
        ("curvature", Some(kappa)) => hfts::units::Criterion::Curvature { kappa },
        ("variance", None) => hfts::units::Criterion::VARIANCE,
        ("variance", Some(lambda)) => hfts::units::Criterion::Variance { lambda },
        (c, _) => {
            return Err(err(format!(
                "criterion {c:?}: expected \"curvature\" (E Eq. 1) or \"variance\" (C)"
            )));
        }
    };
    let p = hfts::UnitParams {
        radius,
        criterion,
        subsample,
        ..Default::default()
    };
    p.validate().map_err(err)?;
    Ok(p)
}

#[pymethods]
impl FingertipSpace {
    /// The fingertip space of a point cloud `points` `(n, 3)` with outward `normals` `(n, 3)`;
    /// without normals they are estimated from `normals_k` neighbours and oriented outward (or
    /// toward `sensor`, the camera position of a single view). Candidates are `subsample` radii
    /// apart (0.5: paper C's subsampling; 0.15: paper E's density).
    #[new]
    #[pyo3(signature = (points, normals=None, radius=0.014, criterion="curvature", threshold=None, normals_k=16, sensor=None, subsample=0.5))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        points: PyReadonlyArray2<'_, f64>,
        normals: Option<PyReadonlyArray2<'_, f64>>,
        radius: f64,
        criterion: &str,
        threshold: Option<f64>,
        normals_k: usize,
        sensor: Option<[f64; 3]>,
        subsample: f64,
    ) -> PyResult<Self> {
        let params = unit_params(radius, criterion, threshold, subsample)?;
        let pts = rows3(&points, "points")?;
        let nrm = normals.as_ref().map(|n| rows3(n, "normals")).transpose()?;
        let inner = py.detach(|| -> Result<_, hfts::HftsError> {
            let estimated = nrm.is_none();
            let mut cloud = hfts::PointCloud::new("cloud", pts, nrm)?;
            if estimated {
                let orientation = match sensor {
                    Some(s) => {
                        cloud = cloud.with_sensor(Vector3::from(s));
                        hfts::normals::Orientation::Auto
                    }
                    None => hfts::normals::Orientation::Outward,
                };
                cloud = hfts::normals::estimate_normals(&cloud, normals_k, orientation)?;
            }
            hfts::FingertipSpace::extract(&cloud, &params)
        });
        Ok(Self {
            inner: inner.map_err(err)?,
        })
    }

    /// The fingertip space of `points` samples (seeded, with the faces' normals) of a mesh file,
    /// candidates `subsample` radii apart.
    #[staticmethod]
    #[pyo3(signature = (path, points=30_000, radius=0.014, criterion="curvature", threshold=None, seed=0, subsample=0.5))]
    #[allow(clippy::too_many_arguments)]
    fn from_mesh(
        py: Python<'_>,
        path: &str,
        points: usize,
        radius: f64,
        criterion: &str,
        threshold: Option<f64>,
        seed: u64,
        subsample: f64,
    ) -> PyResult<Self> {
        let params = unit_params(radius, criterion, threshold, subsample)?;
        if points == 0 {
            return Err(err("points must be at least 1"));
        }
        let inner = py.detach(|| -> Result<_, String> {
            let (mesh, _) = grasp_mesh::Mesh::load(Path::new(path)).map_err(|e| e.to_string())?;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let cloud = hfts::PointCloud::sample_mesh(&mesh, points, &mut rng)
                .map_err(|e| e.to_string())?;
            hfts::FingertipSpace::extract(&cloud, &params).map_err(|e| e.to_string())
        });
        Ok(Self {
            inner: inner.map_err(err)?,
        })
    }

    /// Unit positions `(N, 3)`.
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let p = self.inner.points();
        Array2::from_shape_fn((p.len(), 3), |(i, k)| p[i][k]).into_pyarray(py)
    }

    /// Outward unit normals `(N, 3)`.
    #[getter]
    fn normals<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let p = self.inner.normals();
        Array2::from_shape_fn((p.len(), 3), |(i, k)| p[i][k]).into_pyarray(py)
    }

    /// E Eq. 2's penalty of each unit `(N,)`.
    #[getter]
    fn penalties<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.penalties().to_vec().into_pyarray(py)
    }

    /// Candidates judged (units are the accepted ones).
    #[getter]
    fn candidates(&self) -> usize {
        self.inner.candidates()
    }

    /// The hierarchy `G_Φ`: E's top-down partitioning with threshold `tp` (`builder="top-down"`)
    /// or C's agglomerative clustering cut into `levels` levels (`builder="agglomerative"`).
    #[pyo3(signature = (tp=10, builder="top-down", levels=4, seed=0, eta=1.0))]
    fn hierarchy(
        &self,
        py: Python<'_>,
        tp: usize,
        builder: &str,
        levels: usize,
        seed: u64,
        eta: f64,
    ) -> PyResult<FingertipHierarchy> {
        let builder = match builder {
            "top-down" => hfts::Builder::TopDown { tp },
            "agglomerative" => hfts::Builder::Agglomerative { levels },
            b => {
                return Err(err(format!(
                    "builder {b:?}: expected \"top-down\" (E) or \"agglomerative\" (C)"
                )));
            }
        };
        let params = hfts::HierarchyParams {
            builder,
            seed,
            eta,
            ..Default::default()
        };
        let space = &self.inner;
        let g = py
            .detach(|| hfts::FingertipHierarchy::build(space, &params))
            .map_err(err)?;
        let properties = g.properties(space);
        Ok(FingertipHierarchy {
            inner: g,
            units: space.len(),
            properties,
        })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "FingertipSpace({} units of {} candidates, r = {})",
            self.inner.len(),
            self.inner.candidates(),
            self.inner.params().radius
        )
    }
}

/// The hierarchy `G_Φ` of a fingertip space: nodes by level (0 = single units, the last =
/// the root), each with its units, representative contact and penalty.
#[pyclass(frozen)]
struct FingertipHierarchy {
    inner: hfts::FingertipHierarchy,
    units: usize,
    properties: Vec<hfts::hierarchy::LevelProperties>,
}

#[pymethods]
impl FingertipHierarchy {
    /// Levels, the unit level and the root included.
    #[getter]
    fn levels(&self) -> usize {
        self.inner.levels()
    }

    /// Node count per level, unit level first.
    #[getter]
    fn nodes_per_level(&self) -> Vec<usize> {
        self.inner.nodes_per_level()
    }

    /// The root's node id.
    #[getter]
    fn root(&self) -> u32 {
        self.inner.root()
    }

    /// Node ids of level `l`.
    fn level(&self, l: usize) -> PyResult<Vec<u32>> {
        if l >= self.inner.levels() {
            return Err(err(format!(
                "level {l} does not exist: the hierarchy has {}",
                self.inner.levels()
            )));
        }
        Ok(self.inner.level(l).to_vec())
    }

    /// Node `id`: `level`, `parent` (None at the root), `children`, `units` (indices into the
    /// space), `position`, outward `normal`, `penalty`, same-level `neighbours`.
    fn node<'py>(&self, py: Python<'py>, id: u32) -> PyResult<Bound<'py, PyDict>> {
        if id as usize >= self.inner.node_count() {
            return Err(err(format!(
                "node {id} does not exist: the hierarchy has {}",
                self.inner.node_count()
            )));
        }
        let n = self.inner.node(id);
        let d = PyDict::new(py);
        d.set_item("level", n.level)?;
        d.set_item("parent", n.parent)?;
        d.set_item("children", n.children.clone())?;
        d.set_item("units", n.units.clone().into_pyarray(py))?;
        d.set_item(
            "position",
            n.position
                .iter()
                .copied()
                .collect::<Vec<f64>>()
                .into_pyarray(py),
        )?;
        d.set_item(
            "normal",
            n.normal
                .iter()
                .copied()
                .collect::<Vec<f64>>()
                .into_pyarray(py),
        )?;
        d.set_item("penalty", n.penalty)?;
        d.set_item("neighbours", self.inner.neighbours(id).to_vec())?;
        Ok(d)
    }

    /// For each unit, the index within level `l` of the node holding it: `(N,)`.
    fn labels<'py>(&self, py: Python<'py>, l: usize) -> PyResult<Bound<'py, PyArray1<u32>>> {
        if l >= self.inner.levels() {
            return Err(err(format!(
                "level {l} does not exist: the hierarchy has {}",
                self.inner.levels()
            )));
        }
        Ok(self.inner.partition_labels(l, self.units).into_pyarray(py))
    }

    /// E §3.1's requirements per level with cells of ≥ 2 units: `level`, `cells`,
    /// `similarity_ratio` (< 1: cells group similar units), `spread_cv`, `connected`.
    fn properties<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.properties
            .iter()
            .map(|p| {
                let d = PyDict::new(py);
                d.set_item("level", p.level)?;
                d.set_item("cells", p.cells)?;
                d.set_item("similarity_ratio", p.similarity_ratio)?;
                d.set_item("spread_cv", p.spread_cv)?;
                d.set_item("connected", p.connected)?;
                Ok(d)
            })
            .collect()
    }

    fn __len__(&self) -> usize {
        self.inner.node_count()
    }

    fn __repr__(&self) -> String {
        format!(
            "FingertipHierarchy({} levels, nodes per level {:?})",
            self.inner.levels(),
            self.inner.nodes_per_level()
        )
    }
}

/// A hand with its reachability table, ready to plan HFTS grasps on meshes (Papers C and E):
/// the table is read from the user's cache folder or sampled once and stored there
/// (`cache=False`: in memory only; `table`: a file from `grasp reach-table`). `mu` is the
/// friction coefficient of planning and of the acceptance test.
#[pyclass(frozen)]
struct HandPlanner {
    inner: hand_kin::reach::TableHand,
    mu: f64,
}

#[pymethods]
impl HandPlanner {
    #[new]
    #[pyo3(signature = (urdf, description, mu=0.5, samples=200_000, seed=0, cache=true, table=None, starts=8, screen=32, code="oriented"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        urdf: &str,
        description: &str,
        mu: f64,
        samples: usize,
        seed: u64,
        cache: bool,
        table: Option<&str>,
        starts: usize,
        screen: usize,
        code: &str,
    ) -> PyResult<Self> {
        let code: hand_kin::reach::CodeKind = code.parse().map_err(err)?;
        let hand = hand_kin::Hand::load(Path::new(urdf), Path::new(description)).map_err(err)?;
        let th = py.detach(
            || -> Result<hand_kin::reach::TableHand, hand_kin::HandError> {
                let th = match table {
                    Some(t) => hand_kin::reach::TableHand::load(hand, Path::new(t))?,
                    None => {
                        let params = hand_kin::reach::TableParams {
                            samples,
                            seed,
                            ..Default::default()
                        };
                        let dir = if cache {
                            hand_kin::reach::default_cache_dir()
                        } else {
                            None
                        };
                        hand_kin::reach::TableHand::load_or_build(
                            hand,
                            &params,
                            dir.as_deref(),
                            || {},
                        )?
                        .0
                    }
                };
                th.with_alternatives(starts)
                    .with_polish()
                    .with_screening(screen)
                    .with_accept_params(hand_kin::realise::AcceptParams {
                        mu,
                        ..Default::default()
                    })?
                    .with_code(code)
            },
        );
        Ok(Self {
            inner: th.map_err(err)?,
            mu,
        })
    }

    /// Plans on a mesh file (metres): planning attempts, each realised and judged on the true
    /// mesh, until `grasps` are accepted or `attempts` were made. Returns the accepted grasps,
    /// each a dict: `contacts` and inward `normals` `(3, 3)`, `pads` `(3, 3)`, `joints` (DOF name
    /// → value), `hand_pose` (`translation` (3,), `rotation` quaternion `[w, x, y, z]`), `q`,
    /// `residual`, `position_errors`. With `close`, each planned grasp is executed by closing
    /// the hand (paper C §4.4, as `grasp plan --close`) and accepted at the contacts the closed
    /// hand makes, within two fingertip sizes of the planned ones. `max_residual` and `alpha`
    /// default to the planner's contact code's (`code` of the constructor: 0.4 and 0.2 for
    /// `"oriented"`, 0.15 and 0.4 for `"paper"`, as `grasp plan`).
    #[pyo3(signature = (mesh, grasps=1, attempts=24, max_residual=None, points=30_000, seed=0, close=false, alpha=None))]
    #[allow(clippy::too_many_arguments)]
    fn plan<'py>(
        &self,
        py: Python<'py>,
        mesh: &str,
        grasps: usize,
        attempts: usize,
        max_residual: Option<f64>,
        points: usize,
        seed: u64,
        close: bool,
        alpha: Option<f64>,
    ) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let th = &self.inner;
        let code = th.code();
        let max_residual = max_residual.unwrap_or(code.default_max_residual());
        let alpha = alpha.unwrap_or(code.default_alpha());
        let sizes = (grasps, attempts, points, seed);
        if close {
            let tol = 2.0 * th.hand().desc().radius;
            plan_file(
                py,
                &hand_kin::reach::Closing(th),
                th.hand(),
                mesh,
                sizes,
                (max_residual, tol),
                (self.mu, alpha),
            )
        } else {
            let tol = hand_kin::realise::AcceptParams::default().max_pad_error;
            plan_file(
                py,
                th,
                th.hand(),
                mesh,
                sizes,
                (max_residual, tol),
                (self.mu, alpha),
            )
        }
    }

    /// Plans on one object of a grasp database and writes its result file `out/<stem>.jsonl`
    /// (schema `dexgrasp.batch.v1`, the file `grasp batch` writes: the same bytes for the same
    /// seeds, timing fields aside), unless a complete one is there. `seed` is the database's
    /// base seed (mixed with the file name); `out` must exist (`prepare_output`). Returns the
    /// object's summary: `object`, `file`, `status` (`"planned"`, `"skipped"` or `"failed"`),
    /// `accepted`, `attempts`, `error`, `elapsed_ms`. An unreadable mesh is recorded in its file,
    /// not raised; an unwritable file raises.
    #[pyo3(signature = (mesh, out, grasps=4, attempts=24, max_residual=None, points=30_000, tp=10, seed=0, budget_ms=None, alpha=None))]
    #[allow(clippy::too_many_arguments)]
    fn plan_to_file<'py>(
        &self,
        py: Python<'py>,
        mesh: &str,
        out: &str,
        grasps: usize,
        attempts: usize,
        max_residual: Option<f64>,
        points: usize,
        tp: usize,
        seed: u64,
        budget_ms: Option<u64>,
        alpha: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let th = &self.inner;
        let base = hand_kin::database::DatabaseParams::for_code(th.code());
        let params = hand_kin::database::DatabaseParams {
            grasps,
            attempts,
            budget: budget_ms.map(std::time::Duration::from_millis),
            points,
            tp,
            mu: self.mu,
            max_residual: max_residual.unwrap_or(base.max_residual),
            alpha: alpha.unwrap_or(base.alpha),
            seed,
        };
        let r = py
            .detach(|| {
                hand_kin::database::plan_to_file(
                    th,
                    th.hand(),
                    Path::new(mesh),
                    Path::new(out),
                    &params,
                )
            })
            .map_err(err)?;
        report_dict(py, &r)
    }

    /// The table's answer for contacts: `contacts` and inward `normals` of shape `(m, 3)` (one
    /// grasp) or `(G, m, 3)` (a batch, answered in parallel). Returns `residual` (E Eq. 11's
    /// `R`), `adaptability` (E Eq. 12 of the stored configuration) and `joints`, the stored
    /// configuration `(dof,)` or `(G, dof)`.
    fn reachability<'py>(
        &self,
        py: Python<'py>,
        contacts: &Bound<'py, PyAny>,
        normals: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        reachability(
            py,
            &self.inner,
            self.inner.hand().dof_count(),
            contacts,
            normals,
        )
    }

    /// The table's size (stored self-collision-free configurations).
    fn __len__(&self) -> usize {
        self.inner.len()
    }
}

/// A database object's summary as a dict.
fn report_dict<'py>(
    py: Python<'py>,
    r: &hand_kin::database::ObjectReport,
) -> PyResult<Bound<'py, PyDict>> {
    use hand_kin::database::ObjectStatus;
    let d = PyDict::new(py);
    d.set_item("object", &r.object)?;
    d.set_item("file", r.file.display().to_string())?;
    let (status, accepted, attempts, error) = match &r.status {
        ObjectStatus::Skipped => ("skipped", 0, 0, None),
        ObjectStatus::Planned { accepted, attempts } => ("planned", *accepted, *attempts, None),
        ObjectStatus::Failed(e) => ("failed", 0, 0, Some(e.clone())),
    };
    d.set_item("status", status)?;
    d.set_item("accepted", accepted)?;
    d.set_item("attempts", attempts)?;
    d.set_item("error", error)?;
    d.set_item("elapsed_ms", r.elapsed.as_secs_f64() * 1e3)?;
    Ok(d)
}

/// Contacts and inward normals as `(G, m, 3)` arrays (a `(m, 3)` pair is one grasp): the
/// targets of each grasp (outward normals) and whether the input was a single grasp.
fn target_batch(
    contacts: &Bound<'_, PyAny>,
    normals: &Bound<'_, PyAny>,
) -> PyResult<(Vec<Vec<hfts::hand::Target>>, bool)> {
    let as3 = |a: &Bound<'_, PyAny>| -> PyResult<(numpy::ndarray::Array3<f64>, bool)> {
        if let Ok(x) = a.extract::<PyReadonlyArray3<'_, f64>>() {
            return Ok((x.as_array().to_owned(), false));
        }
        let x: PyReadonlyArray2<'_, f64> = a.extract().map_err(|_| {
            err("contacts and normals must be float64 arrays of shape (m, 3) or (grasps, m, 3)")
        })?;
        let x = x.as_array();
        let (m, d) = x.dim();
        Ok((
            numpy::ndarray::Array3::from_shape_fn((1, m, d), |(_, i, k)| x[[i, k]]),
            true,
        ))
    };
    let (c, single) = as3(contacts)?;
    let (n, _) = as3(normals)?;
    let (g, m, d) = c.dim();
    if d != 3 || n.dim() != (g, m, 3) || m == 0 {
        return Err(err(format!(
            "contacts and normals must both have shape (m, 3) or (grasps, m, 3) with m ≥ 1; got {:?} and {:?}",
            c.shape(),
            n.shape()
        )));
    }
    let t = (0..g)
        .map(|i| {
            (0..m)
                .map(|k| hfts::hand::Target {
                    position: Vector3::new(c[[i, k, 0]], c[[i, k, 1]], c[[i, k, 2]]),
                    normal: -Vector3::new(n[[i, k, 0]], n[[i, k, 1]], n[[i, k, 2]]),
                })
                .collect()
        })
        .collect();
    Ok((t, single))
}

/// Batched reachability queries of any hand model whose configurations are joint vectors.
fn reachability<'py, H>(
    py: Python<'py>,
    model: &H,
    dofs: usize,
    contacts: &Bound<'py, PyAny>,
    normals: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>>
where
    H: hfts::hand::HandModel<Config = Vec<f32>> + Sync,
{
    let (targets, single) = target_batch(contacts, normals)?;
    for t in &targets {
        if t.len() != model.fingertips() {
            return Err(err(format!(
                "this hand grasps with {} fingertips; got {} contacts per grasp",
                model.fingertips(),
                t.len()
            )));
        }
    }
    let answers = py
        .detach(|| {
            targets
                .par_iter()
                .map(|t| model.reachability(t))
                .collect::<Result<Vec<_>, _>>()
        })
        .map_err(err)?;
    let g = answers.len();
    let d = PyDict::new(py);
    let res: Vec<f64> = answers.iter().map(|a| a.residual).collect();
    let ad: Vec<f64> = answers.iter().map(|a| a.adaptability).collect();
    let q = Array2::from_shape_fn((g, dofs), |(i, k)| {
        answers[i].config.get(k).copied().unwrap_or(f32::NAN) as f64
    });
    if single {
        d.set_item("residual", res[0])?;
        d.set_item("adaptability", ad[0])?;
        d.set_item("joints", q.row(0).to_owned().into_pyarray(py))?;
    } else {
        d.set_item("residual", res.into_pyarray(py))?;
        d.set_item("adaptability", ad.into_pyarray(py))?;
        d.set_item("joints", q.into_pyarray(py))?;
    }
    Ok(d)
}

/// The meshes (`.obj`, `.stl`, `.ply`) of a folder in file-name order: the objects of a grasp
/// database, object `i` being the `i`-th (shard `i mod n` of `n`).
#[pyfunction]
fn list_objects(dir: &str) -> PyResult<Vec<String>> {
    Ok(hand_kin::database::list_objects(Path::new(dir))
        .map_err(err)?
        .into_iter()
        .map(|p| p.display().to_string())
        .collect())
}

/// Creates a database's output folder and checks that it is writable (and not `objects`).
#[pyfunction]
fn prepare_output(out: &str, objects: &str) -> PyResult<()> {
    hand_kin::database::prepare_output(Path::new(out), Path::new(objects)).map_err(err)
}

/// Parses a shard spec `"i/n"` (`0 ≤ i < n`) into `(i, n)`.
#[pyfunction]
fn parse_shard(spec: &str) -> PyResult<(usize, usize)> {
    hand_kin::database::parse_shard(spec).map_err(err)
}

/// The seed of an object of a database: the base seed mixed with its file name.
#[pyfunction]
fn object_seed(base: u64, file_name: &str) -> u64 {
    hand_kin::database::object_seed(base, file_name)
}

/// Plans on a mesh file with any URDF hand model and returns the accepted grasps as dicts.
fn plan_file<'py, H>(
    py: Python<'py>,
    model: &H,
    hand: &hand_kin::Hand,
    mesh: &str,
    (grasps, attempts, points, seed): (usize, usize, usize, u64),
    (max_residual, max_position_error): (f64, f64),
    (mu, alpha): (f64, f64),
) -> PyResult<Vec<Bound<'py, PyDict>>>
where
    H: hfts::hand::HandModel<Config = Vec<f32>> + Sync,
    H::Object: Sync,
{
    if grasps == 0 || attempts == 0 || points == 0 {
        return Err(err("grasps, attempts and points must be at least 1"));
    }
    let params = hfts::planner::PlannerParams {
        mu,
        alpha,
        max_residual,
        max_position_error: Some(max_position_error),
        ..Default::default()
    }
    // `grasp plan`'s search (its default, without `--paper-search`).
    .extended();
    params.validate().map_err(err)?;
    let found = py.detach(|| -> Result<_, String> {
        let (m, _) = grasp_mesh::Mesh::load(Path::new(mesh)).map_err(|e| e.to_string())?;
        hand_kin::reach::plan_on_mesh(
            model,
            hand.desc().radius,
            &m,
            &hand_kin::reach::MeshPlan {
                points,
                seed,
                ..Default::default()
            },
            params,
            &hfts::search::SearchParams {
                wanted: grasps,
                budget: std::time::Duration::from_secs(u32::MAX as u64),
                max_attempts: Some(attempts),
                batch: 4,
                seed,
                stop_at_wanted: false,
            },
        )
        .map_err(|e| e.to_string())
    });
    let found = found.map_err(err)?;
    let to2 = |v: &[Vector3]| Array2::from_shape_fn((v.len(), 3), |(i, k)| v[i][k]);
    let mut out = Vec::new();
    for a in found.accepted().take(grasps) {
        let o = &a.outcome;
        let d = PyDict::new(py);
        d.set_item("contacts", to2(&o.contacts).into_pyarray(py))?;
        let inward: Vec<Vector3> = o.normals.iter().map(|n| -n).collect();
        d.set_item("normals", to2(&inward).into_pyarray(py))?;
        d.set_item("pads", to2(&o.realisation.fingertips).into_pyarray(py))?;
        let joints = PyDict::new(py);
        for (dof, v) in hand.kin().dofs().iter().zip(&o.realisation.config) {
            joints.set_item(&dof.name, *v as f64)?;
        }
        d.set_item("joints", joints)?;
        let fingers: Vec<&str> = hand
            .grasp()
            .iter()
            .map(|&t| hand.tips()[t].name.as_str())
            .collect();
        d.set_item("fingers", fingers)?;
        let p = o.realisation.pose;
        let r = p.rotation;
        let pose = PyDict::new(py);
        pose.set_item(
            "translation",
            p.translation
                .vector
                .iter()
                .copied()
                .collect::<Vec<f64>>()
                .into_pyarray(py),
        )?;
        pose.set_item("rotation", vec![r.w, r.i, r.j, r.k].into_pyarray(py))?;
        d.set_item("hand_pose", pose)?;
        d.set_item("q", o.q)?;
        d.set_item("residual", o.residual)?;
        d.set_item("position_errors", o.realisation.position_errors.clone())?;
        d.set_item("retargeted", o.realisation.retargeted)?;
        out.push(d);
    }
    Ok(out)
}

/// A hand planned with Paper D's learned reachability heuristic `R` instead of the k-d table:
/// loaded from a `heuristic.json` (`grasp manifold evolve`'s state), or trained here on a
/// bootstrap manifold (`LearnedPlanner.bootstrap`: uniform self-collision-free configurations,
/// D's generation 0).
#[pyclass(frozen)]
struct LearnedPlanner {
    inner: manifold_learn::LearnedHand,
    mu: f64,
}

#[pymethods]
impl LearnedPlanner {
    /// Loads the heuristic file `heuristic` made for this hand.
    #[new]
    #[pyo3(signature = (urdf, description, heuristic, mu=0.5))]
    fn new(urdf: &str, description: &str, heuristic: &str, mu: f64) -> PyResult<Self> {
        let hand = hand_kin::Hand::load(Path::new(urdf), Path::new(description)).map_err(err)?;
        let h = manifold_learn::Heuristic::load(Path::new(heuristic), &hand).map_err(err)?;
        Self::with(hand, h, mu)
    }

    /// Trains `R` on `samples` uniform self-collision-free configurations (seeded).
    #[staticmethod]
    #[pyo3(signature = (urdf, description, samples=20_000, seed=0, mu=0.5))]
    fn bootstrap(
        py: Python<'_>,
        urdf: &str,
        description: &str,
        samples: usize,
        seed: u64,
        mu: f64,
    ) -> PyResult<Self> {
        let hand = hand_kin::Hand::load(Path::new(urdf), Path::new(description)).map_err(err)?;
        let h = py
            .detach(|| -> Result<_, manifold_learn::LearnError> {
                let col = hand_kin::collision::CollisionModel::new(hand.kin())?;
                let m = manifold_learn::Memory::bootstrap(&hand, &col, samples, seed)?;
                manifold_learn::Heuristic::train(
                    &hand,
                    &m.manifold,
                    &manifold_learn::ForestParams {
                        seed,
                        ..Default::default()
                    },
                )
            })
            .map_err(err)?;
        Self::with(hand, h, mu)
    }

    /// Writes the heuristic (with the hand's fingerprint) for `grasp plan --heuristic`.
    fn save(&self, path: &str) -> PyResult<()> {
        self.inner
            .heuristic()
            .save(Path::new(path), self.inner.hand())
            .map_err(err)
    }

    /// Plans on a mesh file (metres) like `HandPlanner.plan`, with the learned heuristic.
    #[pyo3(signature = (mesh, grasps=1, attempts=24, max_residual=0.15, points=30_000, seed=0))]
    #[allow(clippy::too_many_arguments)]
    fn plan<'py>(
        &self,
        py: Python<'py>,
        mesh: &str,
        grasps: usize,
        attempts: usize,
        max_residual: f64,
        points: usize,
        seed: u64,
    ) -> PyResult<Vec<Bound<'py, PyDict>>> {
        plan_file(
            py,
            &self.inner,
            self.inner.hand(),
            mesh,
            (grasps, attempts, points, seed),
            (
                max_residual,
                hand_kin::realise::AcceptParams::default().max_pad_error,
            ),
            (self.mu, hand_kin::database::DatabaseParams::default().alpha),
        )
    }

    /// `HandPlanner.plan_to_file` with the learned heuristic.
    #[pyo3(signature = (mesh, out, grasps=4, attempts=24, max_residual=0.15, points=30_000, tp=10, seed=0, budget_ms=None))]
    #[allow(clippy::too_many_arguments)]
    fn plan_to_file<'py>(
        &self,
        py: Python<'py>,
        mesh: &str,
        out: &str,
        grasps: usize,
        attempts: usize,
        max_residual: f64,
        points: usize,
        tp: usize,
        seed: u64,
        budget_ms: Option<u64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let params = hand_kin::database::DatabaseParams {
            grasps,
            attempts,
            budget: budget_ms.map(std::time::Duration::from_millis),
            points,
            tp,
            mu: self.mu,
            max_residual,
            alpha: hand_kin::database::DatabaseParams::default().alpha,
            seed,
        };
        let l = &self.inner;
        let r = py
            .detach(|| {
                hand_kin::database::plan_to_file(
                    l,
                    l.hand(),
                    Path::new(mesh),
                    Path::new(out),
                    &params,
                )
            })
            .map_err(err)?;
        report_dict(py, &r)
    }

    /// `HandPlanner.reachability` with the learned heuristic `R`.
    fn reachability<'py>(
        &self,
        py: Python<'py>,
        contacts: &Bound<'py, PyAny>,
        normals: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        reachability(
            py,
            &self.inner,
            self.inner.hand().dof_count(),
            contacts,
            normals,
        )
    }
}

impl LearnedPlanner {
    fn with(hand: hand_kin::Hand, h: manifold_learn::Heuristic, mu: f64) -> PyResult<Self> {
        let inner = manifold_learn::LearnedHand::new(hand, h)
            .and_then(|l| {
                l.with_accept_params(hand_kin::realise::AcceptParams {
                    mu,
                    ..Default::default()
                })
            })
            .map_err(err)?;
        Ok(Self { inner, mu })
    }
}

fn samples(x: PyReadonlyArray2<'_, f64>) -> PyResult<manifold_learn::Samples> {
    let a = x.as_array();
    let data: Vec<f64> = a.iter().copied().collect();
    manifold_learn::Samples::new(a.ncols(), data).map_err(err)
}

/// A Gaussian mixture with full covariances (Paper D's p(Θ | Ω); E's stability model): fitted
/// by EM from a seeded k-means++ start (scikit-learn's algorithm, batched through faer), with a
/// component count given or chosen by BIC (D's Alg. 6).
#[pyclass(frozen)]
struct GaussianMixture {
    inner: manifold_learn::Gmm,
}

#[pymethods]
impl GaussianMixture {
    /// Fits `x` of shape `(n, d)`: `components` components, or — when it is `None` — the least
    /// BIC over 1 … `max_components` (stopping after `patience` counts without improvement;
    /// `patience=None` tries them all). `reg_covar` is added to every covariance's diagonal.
    #[staticmethod]
    #[pyo3(signature = (x, components=None, max_components=10, patience=2, max_iter=100, tol=1e-3, reg_covar=1e-6, seed=0))]
    #[allow(clippy::too_many_arguments)]
    fn fit(
        py: Python<'_>,
        x: PyReadonlyArray2<'_, f64>,
        components: Option<usize>,
        max_components: usize,
        patience: Option<usize>,
        max_iter: usize,
        tol: f64,
        reg_covar: f64,
        seed: u64,
    ) -> PyResult<Self> {
        let data = samples(x)?;
        let em = manifold_learn::gmm::EmParams {
            components: components.unwrap_or(1),
            max_iter,
            tol,
            reg_covar,
            seed,
            ..Default::default()
        };
        let gmm = py.detach(|| match components {
            Some(_) => manifold_learn::Gmm::fit(&data, &em).map(|f| f.gmm),
            None => manifold_learn::gmm::select_bic(
                &data,
                &manifold_learn::gmm::select::SelectParams {
                    max_components,
                    patience,
                },
                &em,
            )
            .map(|s| s.best.gmm),
        });
        Ok(Self {
            inner: gmm.map_err(err)?,
        })
    }

    /// Mixture weights, shape `(k,)`.
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.weights().to_vec().into_pyarray(py)
    }

    /// Component means, shape `(k, d)`.
    #[getter]
    fn means<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let (k, d) = (self.inner.components(), self.inner.dim());
        Array2::from_shape_fn((k, d), |(c, j)| self.inner.mean(c)[j]).into_pyarray(py)
    }

    /// Component covariances, shape `(k, d, d)`.
    #[getter]
    fn covariances<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray3<f64>> {
        let (k, d) = (self.inner.components(), self.inner.dim());
        numpy::ndarray::Array3::from_shape_fn((k, d, d), |(c, i, j)| {
            self.inner.covariance(c)[i * d + j]
        })
        .into_pyarray(py)
    }

    /// `ln p(x_i)` of every row of `x`, shape `(n,)`.
    fn score_samples<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let data = samples(x)?;
        let v = py.detach(|| self.inner.score_samples(&data)).map_err(err)?;
        Ok(v.into_pyarray(py))
    }

    /// The Bayesian information criterion on `x`.
    fn bic(&self, py: Python<'_>, x: PyReadonlyArray2<'_, f64>) -> PyResult<f64> {
        let data = samples(x)?;
        py.detach(|| self.inner.bic(&data)).map_err(err)
    }

    /// `n` samples, shape `(n, d)`, from a seeded stream.
    #[pyo3(signature = (n, seed=0))]
    fn sample<'py>(&self, py: Python<'py>, n: usize, seed: u64) -> Bound<'py, PyArray2<f64>> {
        let s = self
            .inner
            .sample(n, &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed));
        let d = s.dim();
        Array2::from_shape_fn((n, d), |(i, j)| s.row(i)[j]).into_pyarray(py)
    }

    /// Gaussian mixture regression: for each row of `a` (shape `(m, len(input))`, the values of
    /// coordinates `input`), the mean `(m, d − len(input))` and covariance
    /// `(m, d − len(input), d − len(input))` of the other coordinates, in their order.
    fn regress<'py>(
        &self,
        py: Python<'py>,
        a: PyReadonlyArray2<'_, f64>,
        input: Vec<usize>,
    ) -> PyResult<Regression<'py>> {
        let r = manifold_learn::gmm::Gmr::new(&self.inner, &input).map_err(err)?;
        let a = a.as_array();
        let (m, da) = a.dim();
        let db = r.output().len();
        let mut means = Array2::zeros((m, db));
        let mut covs = numpy::ndarray::Array3::zeros((m, db, db));
        let mut p = manifold_learn::gmm::gmr::Prediction::default();
        let mut row = vec![0.0; da];
        for i in 0..m {
            for j in 0..da {
                row[j] = a[(i, j)];
            }
            r.predict_into(&row, &mut p).map_err(err)?;
            for j in 0..db {
                means[(i, j)] = p.mean[j];
                for k in 0..db {
                    covs[(i, j, k)] = p.covariance[j * db + k];
                }
            }
        }
        Ok((means.into_pyarray(py), covs.into_pyarray(py)))
    }

    /// `Σ_k π_k N(c; µ_k, Σ_k + variance·I)`: the mixture's mass in the Gaussian neighbourhood of
    /// `c` (Paper D's Eq. 6).
    fn overlap_isotropic(&self, c: Vec<f64>, variance: f64) -> PyResult<f64> {
        self.inner.overlap_isotropic(&c, variance).map_err(err)
    }

    fn __repr__(&self) -> String {
        format!(
            "GaussianMixture({} components in {}-D)",
            self.inner.components(),
            self.inner.dim()
        )
    }
}

/// Grasp states `(n, 12)` = (K, L, S) rows.
fn states(
    x: PyReadonlyArray2<'_, f64>,
    what: &str,
) -> PyResult<Vec<adapt_ctl::stability::GraspState>> {
    let x = x.as_array();
    let (n, d) = x.dim();
    if d != adapt_ctl::stability::STATE_DIM {
        return Err(err(format!(
            "{what} must have shape (n, {}) — stiffness K (3), rest lengths L (3, m), tactile (f_n, f_t) per fingertip (6, N); got {:?}",
            adapt_ctl::stability::STATE_DIM,
            x.shape()
        )));
    }
    Ok((0..n)
        .map(|i| {
            let r = |j: usize| x[[i, j]];
            adapt_ctl::stability::GraspState {
                stiffness: [r(0), r(1), r(2)],
                rest: [r(3), r(4), r(5)],
                tactile: [r(6), r(7), r(8), r(9), r(10), r(11)],
            }
        })
        .collect())
}

/// Paper E's grasp stability model Θ (E §4): a Gaussian mixture over grasp states
/// `g = (K, L, S)` of stable grasps, a log-likelihood threshold from its ROC curve, the
/// Mahalanobis adapt-or-gait decision and the stiffness regression `E[K | L, S_t]`. States are
/// rows of 12: stiffness K (3, the paper's units), rest lengths L (3, m), tactile readings
/// `(f_n, f_t)` per fingertip (6, N). The same model file as `grasp adapt`'s `model.json`.
#[pyclass(frozen)]
struct StabilityModel {
    inner: adapt_ctl::stability::StabilityModel,
}

#[pymethods]
impl StabilityModel {
    /// Fits Θ on `stable` states (a `holdout` share kept back) and chooses the threshold on the
    /// ROC curve of the held-out stable against the `unstable` states at false-positive rate
    /// `fpr`. Returns `(model, roc)`, `roc` a dict: `auc`, `threshold`, `fpr`, `tpr`,
    /// `positives`, `negatives`, `curve` (k, 3: threshold, fpr, tpr).
    #[staticmethod]
    #[pyo3(signature = (stable, unstable, max_components=16, fpr=0.15, holdout=0.25, sigmas=2.0, reg_covar=0.02, seed=0))]
    #[allow(clippy::too_many_arguments)]
    fn fit<'py>(
        py: Python<'py>,
        stable: PyReadonlyArray2<'py, f64>,
        unstable: PyReadonlyArray2<'py, f64>,
        max_components: usize,
        fpr: f64,
        holdout: f64,
        sigmas: f64,
        reg_covar: f64,
        seed: u64,
    ) -> PyResult<(Self, Bound<'py, PyDict>)> {
        let (st, un) = (states(stable, "stable")?, states(unstable, "unstable")?);
        let params = adapt_ctl::stability::StabilityParams {
            max_components,
            fpr,
            holdout,
            sigmas,
            reg_covar,
            seed,
        };
        let (inner, roc) = py
            .detach(|| adapt_ctl::stability::StabilityModel::fit(&st, &un, &params))
            .map_err(err)?;
        let d = PyDict::new(py);
        d.set_item("auc", roc.auc)?;
        d.set_item("threshold", roc.chosen.threshold)?;
        d.set_item("fpr", roc.chosen.fpr)?;
        d.set_item("tpr", roc.chosen.tpr)?;
        d.set_item("positives", roc.positives)?;
        d.set_item("negatives", roc.negatives)?;
        let mut curve = Array2::<f64>::zeros((roc.points.len(), 3));
        for (i, p) in roc.points.iter().enumerate() {
            curve[[i, 0]] = p.threshold;
            curve[[i, 1]] = p.fpr;
            curve[[i, 2]] = p.tpr;
        }
        d.set_item("curve", curve.into_pyarray(py))?;
        Ok((Self { inner }, d))
    }

    /// A model from its JSON text (`to_json`, or `grasp adapt`'s `model.json`), validated.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        adapt_ctl::stability::StabilityModel::from_json(text)
            .map(|inner| Self { inner })
            .map_err(err)
    }

    /// A model from a JSON file.
    #[staticmethod]
    fn load(path: &str) -> PyResult<Self> {
        let text =
            std::fs::read_to_string(path).map_err(|e| err(format!("reading {path}: {e}")))?;
        adapt_ctl::stability::StabilityModel::from_json(&text)
            .map(|inner| Self { inner })
            .map_err(|e| err(format!("{path}: {e}")))
    }

    /// The model as JSON text.
    fn to_json(&self) -> String {
        self.inner.to_json()
    }

    /// Writes the model's JSON to `path`.
    fn save(&self, path: &str) -> PyResult<()> {
        std::fs::write(path, self.inner.to_json()).map_err(|e| err(format!("writing {path}: {e}")))
    }

    /// The log-likelihood threshold of "stable" (standardised states).
    #[getter]
    fn threshold(&self) -> f64 {
        self.inner.threshold()
    }

    /// The Mahalanobis bound of "within" (adapt stiffness rather than gait).
    #[getter]
    fn mahalanobis_threshold(&self) -> f64 {
        self.inner.mahalanobis_threshold()
    }

    /// Number of mixture components.
    #[getter]
    fn components(&self) -> usize {
        self.inner.gmm().components()
    }

    /// Θ's verdict on each row of `states` (n, 12): dict of arrays `log_likelihood`, `stable`
    /// (bool), `nearest` (component), `mahalanobis`, `within` (bool: adapt stiffness; else gait).
    fn assess<'py>(
        &self,
        py: Python<'py>,
        states_: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let gs = states(states_, "states")?;
        let out: Result<Vec<_>, _> =
            py.detach(|| gs.par_iter().map(|g| self.inner.assess(g)).collect());
        let out = out.map_err(err)?;
        let d = PyDict::new(py);
        column(&d, "log_likelihood", &out, |a| a.log_likelihood)?;
        column(&d, "stable", &out, |a| a.stable)?;
        column(&d, "nearest", &out, |a| a.nearest as u32)?;
        column(&d, "mahalanobis", &out, |a| a.mahalanobis)?;
        column(&d, "within", &out, |a| a.within)?;
        Ok(d)
    }

    /// The adapted stiffness `E[K | L, S_t]` (Gaussian mixture regression) per row of
    /// `states` (n, 12): an (n, 3) array in the paper's stiffness units.
    fn adapt_stiffness<'py>(
        &self,
        py: Python<'py>,
        states_: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let gs = states(states_, "states")?;
        let out: Result<Vec<[f64; 3]>, _> = py.detach(|| {
            gs.par_iter()
                .map(|g| self.inner.adapt_stiffness(g))
                .collect()
        });
        let out = out.map_err(err)?;
        let mut a = Array2::<f64>::zeros((out.len(), 3));
        for (i, k) in out.iter().enumerate() {
            for j in 0..3 {
                a[[i, j]] = k[j];
            }
        }
        Ok(a.into_pyarray(py))
    }

    /// The rest lengths `L*` (m) of component `k`: where finger gaiting aims.
    fn target_rest(&self, k: usize) -> PyResult<[f64; 3]> {
        self.inner.target_rest(k).ok_or_else(|| {
            err(format!(
                "component {k} out of range (the model has {})",
                self.inner.gmm().components()
            ))
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "StabilityModel({} components, threshold {:.3})",
            self.inner.gmm().components(),
            self.inner.threshold()
        )
    }
}

/// One simulated trial of Paper E's in-hand adaptation, `grasp adapt`'s pipeline: plans `runs`
/// grasps with `planner`'s hand on the mesh file, keeps the best that holds the object
/// (`weight_g` grams, or `density` kg/m³, over the mesh's volume), trains Θ on `train_trials`
/// simulated trials of those grasps unless `model` is given, then fills the object
/// (`scenario="fill"`) or shakes the hand (`"shake"`, `axis`, `load_g` added grams) with
/// `method` `"hfts"` (stiffness adaptation and HFTS gaiting), `"baseline"` (Paper E's reference 32) or `"none"`.
/// The simulation's friction is the planner's µ. Returns a dict: the verdict (`outcome`,
/// `end_time_s`, `held_weight_g`, `added_mass_g`, `max_accel_ms2`, `static_capacity_n`,
/// `gaits`, `adapting_steps`, `object_mass_g`, `contacts`), `model` (the `StabilityModel`),
/// `auc` (None when given), `planned_runs`, `accepted_runs`, `holding_grasps`, and `series`
/// (arrays per 10 ms sample: `t`, `states` (n, 12: K, L, S — `StabilityModel.assess` takes
/// them), `log_likelihood`, `mahalanobis`, `stable` (1/0, nan without Θ), `gaiting` (finger or
/// -1), `added_mass`, `accel` (n, 3), `offset`, `touching`). Tactile readings are simulated.
#[pyfunction]
#[pyo3(signature = (planner, mesh, scenario="fill", weight_g=None, density=None, method="hfts", axis="horizontal", load_g=20.0, model=None, train_trials=48, runs=16, seed=0))]
#[allow(clippy::too_many_arguments)]
fn adapt_trial<'py>(
    py: Python<'py>,
    planner: &HandPlanner,
    mesh: &str,
    scenario: &str,
    weight_g: Option<f64>,
    density: Option<f64>,
    method: &str,
    axis: &str,
    load_g: f64,
    model: Option<&StabilityModel>,
    train_trials: usize,
    runs: usize,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    use adapt_ctl::body::{Collision, ObjectBody};
    use adapt_ctl::trial::{Method, Scenario, ShakeAxis};
    if !(load_g.is_finite() && load_g >= 0.0) {
        return Err(err(format!("load_g = {load_g}: must be finite and ≥ 0")));
    }
    let scenario = match (scenario, axis) {
        ("fill", _) => Scenario::fill(),
        ("shake", "horizontal") => Scenario::shake(ShakeAxis::Horizontal, load_g * 1e-3),
        ("shake", "vertical") => Scenario::shake(ShakeAxis::Vertical, load_g * 1e-3),
        ("shake", a) => {
            return Err(err(format!("axis {a:?}: \"horizontal\" or \"vertical\"")));
        }
        (s, _) => return Err(err(format!("scenario {s:?}: \"fill\" or \"shake\""))),
    };
    let method = match method {
        "hfts" => Method::Hfts,
        "baseline" => Method::Baseline,
        "none" => Method::None,
        m => {
            return Err(err(format!(
                "method {m:?}: \"hfts\", \"baseline\" or \"none\""
            )));
        }
    };
    let (m, _) =
        grasp_mesh::Mesh::load(Path::new(mesh)).map_err(|e| err(format!("{mesh}: {e}")))?;
    let body = match (weight_g, density) {
        (Some(w), None) => ObjectBody::with_mass(&m, w * 1e-3, Collision::default()),
        (None, Some(d)) => ObjectBody::from_mesh(&m, d, Collision::default()),
        _ => {
            return Err(err(
                "give the object's weight_g or its density (one of them)",
            ));
        }
    }
    .map_err(err)?;
    let th = &planner.inner;
    let mut params =
        adapt_ctl::session::SessionParams::new(scenario, method, th.hand().desc().radius);
    params.runs = runs;
    params.train_trials = train_trials;
    params.seed = seed;
    params.sim.friction = planner.mu;
    let given = model.map(|m| m.inner.clone());
    let s = py
        .detach(|| {
            adapt_ctl::session::run_session(
                th,
                &m,
                &body,
                given,
                &params,
                &adapt_ctl::session::Progress::default(),
            )
        })
        .map_err(err)?;
    let r = &s.result;
    let d = PyDict::new(py);
    d.set_item("object_mass_g", body.mass() * 1e3)?;
    d.set_item("scenario", format!("{:?}", params.scenario))?;
    d.set_item("method", method.label())?;
    d.set_item("outcome", format!("{:?}", r.outcome))?;
    d.set_item("end_time_s", r.end_time)?;
    d.set_item("held_weight_g", (r.object_mass + r.added_mass) * 1e3)?;
    d.set_item("added_mass_g", r.added_mass * 1e3)?;
    d.set_item("max_accel_ms2", r.max_accel)?;
    d.set_item("static_capacity_n", r.static_capacity)?;
    d.set_item("gaits", r.gaits.len())?;
    d.set_item("adapting_steps", r.adapting_steps)?;
    d.set_item(
        "contacts",
        Array2::from_shape_fn((3, 3), |(i, k)| s.grasp.contacts[i][k]).into_pyarray(py),
    )?;
    d.set_item("planned_runs", s.planned.runs)?;
    d.set_item("accepted_runs", s.planned.accepted)?;
    d.set_item("holding_grasps", s.planned.grasps.len())?;
    d.set_item("auc", s.training.as_ref().map(|t| t.roc.auc))?;
    let n = r.series.len();
    let series = PyDict::new(py);
    let rows = &r.series;
    column(&series, "t", rows, |p| p.t)?;
    series.set_item(
        "states",
        Array2::from_shape_fn((n, adapt_ctl::stability::STATE_DIM), |(i, j)| {
            let p = &rows[i];
            adapt_ctl::stability::GraspState {
                stiffness: p.stiffness,
                rest: p.rest,
                tactile: p.tactile,
            }
            .to_array()[j]
        })
        .into_pyarray(py),
    )?;
    column(&series, "log_likelihood", rows, |p| {
        p.log_likelihood.unwrap_or(f64::NAN)
    })?;
    column(&series, "mahalanobis", rows, |p| {
        p.mahalanobis.unwrap_or(f64::NAN)
    })?;
    column(&series, "stable", rows, |p| {
        p.stable.map_or(f64::NAN, |b| f64::from(u8::from(b)))
    })?;
    column(&series, "gaiting", rows, |p| {
        p.gaiting.map_or(-1, |g| g as i64)
    })?;
    column(&series, "added_mass", rows, |p| p.added_mass)?;
    series.set_item(
        "accel",
        Array2::from_shape_fn((n, 3), |(i, k)| rows[i].accel[k]).into_pyarray(py),
    )?;
    column(&series, "offset", rows, |p| p.offset)?;
    column(&series, "touching", rows, |p| p.touching as u32)?;
    d.set_item("series", series)?;
    d.set_item("model", StabilityModel { inner: s.model })?;
    Ok(d)
}

#[pymodule]
fn _dexgrasp(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("DexgraspError", m.py().get_type::<DexgraspError>())?;
    m.add_function(wrap_pyfunction!(quality, m)?)?;
    m.add_function(wrap_pyfunction!(critical_mu, m)?)?;
    m.add_function(wrap_pyfunction!(sensitivity, m)?)?;
    m.add_function(wrap_pyfunction!(adapt_trial, m)?)?;
    m.add_function(wrap_pyfunction!(load_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(plan_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(list_objects, m)?)?;
    m.add_function(wrap_pyfunction!(prepare_output, m)?)?;
    m.add_function(wrap_pyfunction!(parse_shard, m)?)?;
    m.add_function(wrap_pyfunction!(object_seed, m)?)?;
    m.add("BATCH_SCHEMA", hand_kin::database::SCHEMA)?;
    m.add("TIMING_FIELDS", hand_kin::database::TIMING_FIELDS.to_vec())?;
    m.add_class::<Hand>()?;
    m.add_class::<FingertipSpace>()?;
    m.add_class::<FingertipHierarchy>()?;
    m.add_class::<HandPlanner>()?;
    m.add_class::<GaussianMixture>()?;
    m.add_class::<LearnedPlanner>()?;
    m.add_class::<StabilityModel>()?;
    m.add("STATE_DIM", adapt_ctl::stability::STATE_DIM)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
