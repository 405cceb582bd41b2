//! Allocate the tolerances of a small assembly stack-up from a script.
//!
//! A gap is set by three parts: two lengths (a housing bore depth and a spacer, each 1 mm per mm)
//! and a squareness angle seen over a 40 mm lever (40 mm per rad). The gap must hold ±0.1 mm
//! worst case; each tolerance costs A + B/t, tight angles being dearer to make. The problem is
//! written as the text of a problem file, so it is checked like one.
//!
//! Run: `cargo run --example allocate_stackup`.

use tolalloc::Problem;
use tolalloc::workflow::{self, Request};

const STACKUP: &str = r#"
name = "stack-up"
description = "gap between housing and spacer"
[units]
length = "mm"
angle = "deg"

[linear]
parameters = [
  { name = "bore_depth", dimension = "length", tolerance = "0.05 mm" },
  { name = "spacer", dimension = "length", tolerance = "0.05 mm" },
  { name = "squareness", dimension = "angle", tolerance = "0.1 deg" },
]
[[linear.cases]]
name = "gap"
# mm of gap per unit error: 1 mm/mm, -1 mm/mm, 40 mm/rad.
rows = [[1, -1, "40 mm/rad"]]

[allocation]
target = "0.1 mm"
[allocation.bounds]
length = ["0.005 mm", "0.2 mm"]
angle = ["0.005 deg", "1 deg"]
[allocation.cost.parameters]
bore_depth = { model = "reciprocal", a = 2, b = 0.2, unit = "mm" }    # 2 + 4 at 0.05 mm
spacer = { model = "reciprocal", a = 1, b = 0.1, unit = "mm" }        # 1 + 2 at 0.05 mm
squareness = { model = "reciprocal", a = 1, b = 0.1, unit = "deg" }   # 1 + 1 at 0.1 deg
"#;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let problem = Problem::from_toml_str(STACKUP, "stackup.toml")?;
    let outcome = workflow::allocate(&problem, &Request::default(), Default::default())?;
    let result = &outcome.allocation;
    println!("status: {}", result.status.name());
    let units = problem.units();
    for t in &result.tolerances {
        let value = units.from_si(t.dimension, t.value);
        let unit = units.symbol(t.dimension);
        println!(
            "  {:<11} ±{value:.5} {unit:<3}  cost {:.3}",
            t.name,
            t.cost.unwrap_or(0.0)
        );
    }
    if let (Some(cost), Some(marginal)) = (result.total_cost, result.marginal_cost) {
        println!(
            "total cost {cost:.3}; loosening the gap by 0.01 mm saves {:.3}",
            -marginal * 1e-5
        );
    }
    if let Some(check) = &outcome.check {
        println!(
            "check: {} (worst case {:.5} mm)",
            if check.passed() { "passed" } else { "FAILED" },
            check.linear.max.position * 1e3
        );
    }
    Ok(())
}
