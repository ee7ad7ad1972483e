//! Covariance analysis: the achievable accuracy of the default plan for a
//! sweep of navigation times after each turn, before any bench time is
//! spent. No data is simulated: the Riccati equation runs along the
//! nominal motion.
//!
//! Run: `cargo run --release -p sinscal --example 02_plan_accuracy [PRESET]`

use sinscal::{analyze, CalibrationOptions, Param, Plan, UnitSpec};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let preset = std::env::args().nth(1).unwrap_or_else(|| "nav".into());
    let unit = UnitSpec::preset(&preset).ok_or(format!("unknown preset '{preset}'"))?;
    let plan = Plan::default_plan();
    let opts = CalibrationOptions::for_unit(&unit);
    let taus = [30.0, 120.0, 600.0];
    let runs = taus
        .iter()
        .map(|&t| analyze(&plan, &unit, &opts, Some(t)))
        .collect::<Result<Vec<_>, _>>()?;

    println!(
        "posterior sigma / prior sigma (%), unit '{preset}', plan '{}'",
        plan.name
    );
    print!("{:<12}", "tau (s)");
    for t in taus {
        print!(" {t:>8}");
    }
    println!();
    for p in Param::BASE {
        print!("{:<12}", p.name());
        for a in &runs {
            print!(" {:>8.2}", 100.0 * a.rows[p.index()].ratio());
        }
        println!();
    }
    for a in &runs {
        if let Some(w) = a.weakest.first() {
            println!(
                "tau {:>6} s, weakest direction: {}",
                a.tau_s.unwrap_or(0.0),
                w.describe()
            );
        }
    }
    Ok(())
}
