//! One dataset row: a sample's inputs, outputs, status and solver statistics.

use super::campaign::{Campaign, Sample};
use crate::fe::stepping::{ReasonClass, SolveReport, Status};
use crate::params::Params;
use crate::scene::SceneOutput;
use std::time::Instant;

#[derive(Clone, Debug)]
pub struct Row {
    pub index: u64,
    pub seed: u64,
    pub split: &'static str,
    pub params: Params,
    /// "ok" or "failed".
    pub status: &'static str,
    pub reason: Option<String>,
    /// `None` on ok rows.
    pub reason_class: Option<ReasonClass>,
    /// One per campaign scalar; `None` on failure.
    pub scalars: Vec<Option<f64>>,
    /// One per (curve, column) of the campaign, `points` values each; `None` on failure.
    pub curves: Vec<Option<Vec<f64>>>,
    /// One per campaign field; `None` on failure.
    pub fields: Vec<Option<Vec<f64>>>,
    /// One per campaign array, flattened row-major; `None` on failure.
    pub arrays: Vec<Option<Vec<f64>>>,
    pub steps: u64,
    pub newton_iterations: u64,
    pub cutbacks: u64,
    pub final_residual: f64,
    pub wall_time_s: f64,
}

/// Resamples a curve column at `points` positions evenly spaced in row index.
pub fn resample(values: &[f64], points: usize) -> Vec<f64> {
    if values.len() == 1 {
        return vec![values[0]; points];
    }
    (0..points)
        .map(|k| {
            let pos = k as f64 * (values.len() - 1) as f64 / (points - 1) as f64;
            let i = (pos.floor() as usize).min(values.len() - 2);
            let w = pos - i as f64;
            values[i] + w * (values[i + 1] - values[i])
        })
        .collect()
}

/// Scalars, curve columns, fields and arrays of one row (`None` where absent).
type Outputs = (Vec<Option<f64>>, Vec<Option<Vec<f64>>>, Vec<Option<Vec<f64>>>, Vec<Option<Vec<f64>>>);

fn outputs(c: &Campaign, out: &SceneOutput) -> Result<Outputs, (ReasonClass, String)> {
    let other = |e: String| (ReasonClass::Other, e);
    let non_finite = |e: String| (ReasonClass::NonFiniteOutput, e);
    let mut scalars = Vec::new();
    for name in &c.scalars {
        let v = *out.scalars.get(name).ok_or_else(|| other(format!("scene did not produce scalar {name}")))?;
        if !v.is_finite() {
            return Err(non_finite(format!("non-finite output {name} = {v}")));
        }
        scalars.push(Some(v));
    }
    let mut curves = Vec::new();
    for co in &c.curves {
        let curve = out
            .curves
            .iter()
            .find(|x| x.name == co.name)
            .ok_or_else(|| other(format!("scene did not produce curve {}", co.name)))?;
        for col in &co.columns {
            let v = curve.column(col).ok_or_else(|| other(format!("curve {} has no column {col}", co.name)))?;
            if v.is_empty() {
                return Err(other(format!("curve {} is empty", co.name)));
            }
            let r = resample(&v, co.points);
            if let Some(bad) = r.iter().find(|x| !x.is_finite()) {
                return Err(non_finite(format!("non-finite value {bad} in curve {}.{col}", co.name)));
            }
            curves.push(Some(r));
        }
    }
    let mut fields = Vec::new();
    for f in &c.fields {
        let v = super::campaign::field_values(out, &f.name, f.snapshot).map_err(other)?;
        if v.len() != f.len {
            return Err(other(format!(
                "field {} has {} values, the campaign's probe had {} (sampled parameters change the mesh)",
                f.name,
                v.len(),
                f.len
            )));
        }
        if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
            return Err(non_finite(format!("non-finite value {bad} in field {}", f.name)));
        }
        fields.push(Some(v));
    }
    let mut arrays = Vec::new();
    for a in &c.arrays {
        let v = out
            .arrays
            .iter()
            .find(|x| x.name == a.decl.name)
            .ok_or_else(|| other(format!("scene did not produce array {}", a.decl.name)))?;
        if v.shape != a.shape {
            return Err(other(format!("array {} has shape {:?}, the campaign's {:?}", a.decl.name, v.shape, a.shape)));
        }
        if let Some(bad) = v.values.iter().find(|x| !x.is_finite()) {
            return Err(non_finite(format!("non-finite value {bad} in array {}", a.decl.name)));
        }
        arrays.push(Some(v.values.clone()));
    }
    Ok((scalars, curves, fields, arrays))
}

/// A sample's row and what the scene returned, so a caller drawing its results uses this
/// very run: absent when the sample was invalid or the scene stopped with an error, except
/// over the budget, where it is the failed run's (status `budget_exceeded`, as the row's).
pub struct Run {
    pub row: Row,
    pub output: Option<SceneOutput>,
}

/// Runs sample `index` under the campaign's budget. Never panics on a solver failure: the
/// row says why.
pub fn compute(c: &Campaign, index: u64) -> Run {
    let t0 = Instant::now();
    let Sample { seed, split, params, .. } = c.sample(index);
    let n_curves: usize = c.curves.iter().map(|x| x.columns.len()).sum();
    let mut row = Row {
        index,
        seed,
        split,
        params: c.base.clone(),
        status: "failed",
        reason: None,
        reason_class: None,
        scalars: vec![None; c.scalars.len()],
        curves: vec![None; n_curves],
        fields: vec![None; c.fields.len()],
        arrays: vec![None; c.arrays.len()],
        steps: 0,
        newton_iterations: 0,
        cutbacks: 0,
        final_residual: 0.0,
        wall_time_s: 0.0,
    };
    let (result, over) = crate::budget::run(c.budget, || {
        params.and_then(|p| {
            row.params = p;
            c.scene.run(&row.params)
        })
    });
    let (failure, mut output) = match result {
        Err(e) => (Some((ReasonClass::InvalidSample, format!("invalid sample: {e}"))), None),
        Ok(out) => {
            row.steps = out.report.steps as u64;
            row.newton_iterations = out.report.newton_iterations as u64;
            row.cutbacks = out.report.cutbacks as u64;
            row.final_residual = out.report.final_residual;
            let failure = match &out.report.status {
                Status::Failed(class, r) => Some((*class, r.clone())),
                Status::Ok => match outputs(c, &out) {
                    Ok((s, cv, fv, av)) => {
                        row.scalars = s;
                        row.curves = cv;
                        row.fields = fv;
                        row.arrays = av;
                        None
                    }
                    Err(e) => Some(e),
                },
            };
            (failure, Some(out))
        }
    };
    match (failure, over) {
        (None, None) => row.status = "ok",
        // However the scene reported the stop (an error, a failed status, or not at all
        // when a search swallowed it), an overrun is the cause: the budget says which limit.
        (_, Some(why)) => {
            // The output says so too (as `morphgen run` has it), so results drawn from it
            // are those of a failed run.
            let mut out = output.take().unwrap_or_else(|| SceneOutput::failed(SolveReport::new(0.0)));
            out.report.status = Status::Failed(ReasonClass::BudgetExceeded, why.clone());
            output = Some(out);
            (row.reason_class, row.reason) = (Some(ReasonClass::BudgetExceeded), Some(why));
            row.scalars.iter_mut().for_each(|v| *v = None);
            row.curves.iter_mut().for_each(|v| *v = None);
            row.fields.iter_mut().for_each(|v| *v = None);
            row.arrays.iter_mut().for_each(|v| *v = None);
        }
        (Some((class, why)), None) => (row.reason_class, row.reason) = (Some(class), Some(why)),
    }
    row.wall_time_s = t0.elapsed().as_secs_f64();
    Run { row, output }
}

#[cfg(test)]
mod tests {
    use super::resample;
    use crate::params::{Params, Spec};
    use crate::scene::{ArrayDecl, Headline, OutputDecl, Scene, SceneOutput};

    /// A scene that finishes with every output although its budget tripped on the way (as
    /// a search that swallows the stop of one of its tries does).
    struct SwallowsTheStop(Box<dyn Scene>);

    impl Scene for SwallowsTheStop {
        fn name(&self) -> &'static str {
            self.0.name()
        }
        fn about(&self) -> &'static str {
            self.0.about()
        }
        fn specs(&self) -> Vec<Spec> {
            self.0.specs()
        }
        fn run(&self, params: &Params) -> Result<SceneOutput, String> {
            let out = self.0.run(params)?;
            let _ = crate::budget::step(u64::MAX / 2);
            Ok(out)
        }
        fn outputs(&self) -> OutputDecl {
            self.0.outputs()
        }
        fn arrays(&self) -> Vec<ArrayDecl> {
            self.0.arrays()
        }
        fn headline(&self) -> Headline {
            self.0.headline()
        }
    }

    /// An overrun row is a failed row with no outputs at all: arrays are cleared like
    /// scalars, curves and fields ("none on failure").
    #[test]
    fn an_overrun_row_keeps_no_outputs() {
        let text = r#"
[campaign]
scene = "lce_voxel_beam"
samples = 2
seed = 1
design = "iid"

[fixed.design]
nx = 8
ny = 2

[fixed.output]
fields = false
shape_points = 5
shape_temperatures = ["150 degC"]

[sample."design.voxels"]
dist = "categorical_grid"
probabilities = { x = 0.5, p = 0.5 }

[outputs]
scalars = ["tip_y_end"]
arrays = ["shape", "curvature"]
"#;
        let mut c = super::Campaign::parse(text).unwrap();
        let plain = super::compute(&c, 0).row;
        assert_eq!(plain.status, "ok", "{:?}", plain.reason);
        assert!(plain.arrays.iter().all(|a| a.is_some()));
        c.scene = Box::new(SwallowsTheStop(c.scene));
        let r = super::compute(&c, 0).row;
        assert_eq!((r.status, r.reason_class), ("failed", Some(super::ReasonClass::BudgetExceeded)), "{:?}", r.reason);
        assert!(r.scalars.iter().all(|v| v.is_none()) && r.curves.iter().all(|v| v.is_none()));
        assert!(r.fields.iter().all(|v| v.is_none()));
        assert!(r.arrays.iter().all(|v| v.is_none()), "a failed row keeps its arrays");
    }

    #[test]
    fn resampling_keeps_ends_and_is_linear() {
        let v = [0.0, 1.0, 4.0];
        assert_eq!(resample(&v, 5), vec![0.0, 0.5, 1.0, 2.5, 4.0]);
        assert_eq!(resample(&v, 3), v.to_vec());
        assert_eq!(resample(&[2.0], 3), vec![2.0; 3]);
    }
}
