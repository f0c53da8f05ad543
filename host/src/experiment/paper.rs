//! The paper's ACT success rates (Tables 1, 3 and 5: 1000 training
//! demonstrations, images, 200 test states), set beside ours in the table.

use super::suites::Suite;
use crate::pipeline::generate::GenerateMethod;

/// What the paper's figures are, for the table's header.
pub const PAPER_NOTE: &str =
    "the paper's ACT (images, 1000 training demonstrations, 200 test states)";

/// The paper's ACT success rate in percent for `method` on `task`'s
/// `suite`, where the paper reports one.
pub fn act_success(task: &str, suite: Suite, method: GenerateMethod) -> Option<f64> {
    use GenerateMethod::{Dg, DgStar, SmgStar, Src};
    // Columns: 1 Src, SMG*, DG*, DG; NaN where the paper has no figure.
    let row: [f64; 4] = match (suite, task) {
        (Suite::DgTest, "rope") => [0.0, 68.0, 90.0, 90.5],
        (Suite::DgTest, "toy") => [0.0, 73.0, 49.0, 75.5],
        (Suite::DgTest, "cloth") => [4.0, 3.5, 1.5, 11.0],
        (Suite::SmgTest, "rope") => [f64::NAN, 94.0, 78.5, 77.5],
        (Suite::SmgTest, "toy") => [f64::NAN, 90.0, 76.0, 83.5],
        (Suite::SmgTest, "cloth") => [f64::NAN, 6.5, 10.0, 13.0],
        (Suite::Hard, "toy") => [f64::NAN, 45.5, 37.5, 55.5],
        (Suite::Hard, "cloth") => [f64::NAN, 11.0, 6.0, 5.5],
        _ => return None,
    };
    let value = match method {
        Src => row[0],
        SmgStar => row[1],
        DgStar => row[2],
        Dg => row[3],
    };
    (!value.is_nan()).then_some(value)
}
