//! One dataset row: a sample's inputs, outputs, status and solver statistics.

use super::campaign::Campaign;
use crate::fe::stepping::{ReasonClass, Status};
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

/// Runs sample `index`. Never panics on a solver failure: the row says why.
pub fn compute(c: &Campaign, index: u64) -> Row {
    let t0 = Instant::now();
    let seed = super::design::sample_seed(c.seed, index);
    let split = super::design::split(c.seed, index, c.split);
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
        c.params_of(index).and_then(|p| {
            row.params = p;
            c.scene.run(&row.params)
        })
    });
    let failure = match result {
        Err(e) => Some((ReasonClass::InvalidSample, format!("invalid sample: {e}"))),
        Ok(out) => {
            row.steps = out.report.steps as u64;
            row.newton_iterations = out.report.newton_iterations as u64;
            row.cutbacks = out.report.cutbacks as u64;
            row.final_residual = out.report.final_residual;
            match &out.report.status {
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
            }
        }
    };
    match (failure, over) {
        (None, None) => row.status = "ok",
        // However the scene reported the stop (an error, a failed status, or not at all
        // when a search swallowed it), an overrun is the cause: the budget says which limit.
        (_, Some(why)) => {
            (row.reason_class, row.reason) = (Some(ReasonClass::BudgetExceeded), Some(why));
            row.scalars.iter_mut().for_each(|v| *v = None);
            row.curves.iter_mut().for_each(|v| *v = None);
            row.fields.iter_mut().for_each(|v| *v = None);
        }
        (Some((class, why)), None) => (row.reason_class, row.reason) = (Some(class), Some(why)),
    }
    row.wall_time_s = t0.elapsed().as_secs_f64();
    row
}

#[cfg(test)]
mod tests {
    use super::resample;

    #[test]
    fn resampling_keeps_ends_and_is_linear() {
        let v = [0.0, 1.0, 4.0];
        assert_eq!(resample(&v, 5), vec![0.0, 0.5, 1.0, 2.5, 4.0]);
        assert_eq!(resample(&v, 3), v.to_vec());
        assert_eq!(resample(&[2.0], 3), vec![2.0; 3]);
    }
}
