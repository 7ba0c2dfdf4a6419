//! `helfand theory`: Enskog predictions with Henderson's g₂ and Luding's g₂ᴸ.

use crate::args::positive;
use anyhow::{bail, Result};
use clap::Args;
use helfand_engine::theory::{Enskog, LudingParams, NU_MAX};
use helfand_engine::MIN_PACKING;
use serde_json::json;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct TheoryArgs {
    /// Packing fraction ν (0 < ν < π/(2√3)).
    #[arg(long, value_parser = positive, allow_negative_numbers = true)]
    pub nu: f64,
    /// Crossover density ν_c of Luding's g₂ᴸ.
    #[arg(long, default_value_t = LudingParams::default().nu_c, value_parser = positive, allow_negative_numbers = true)]
    pub nu_c: f64,
    /// Width m₀ of Luding's merging function.
    #[arg(long, default_value_t = LudingParams::default().m0, value_parser = positive, allow_negative_numbers = true)]
    pub m0: f64,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

fn values(e: &Enskog) -> serde_json::Value {
    json!({
        "g2": e.g2,
        "z": e.z,
        "collision_rate_per_disk": e.collision_rate_per_disk,
        "mean_free_time": e.mean_free_time,
        "diffusion": e.diffusion,
        "shear_viscosity": e.shear_viscosity,
        "bulk_viscosity": e.bulk_viscosity,
        "heat_conductivity": e.heat_conductivity,
    })
}

pub fn run(args: TheoryArgs) -> Result<ExitCode> {
    let shortest = crate::shared::shortest;
    if args.nu >= NU_MAX {
        bail!(
            "invalid --nu: {} is not below close packing {NU_MAX:.6}",
            shortest(args.nu)
        );
    }
    // Luding's merging term m(ν)·P_dense/(2ν) grows as 1/ν: at ν = 1e-300 it made g₂ᴸ = 1e270
    if args.nu < MIN_PACKING {
        bail!(
            "invalid --nu: {} is below {MIN_PACKING:e}, the most dilute state helfand simulates; there Henderson's g2 is 1 within {:.0e} and Luding's g2 formula is meaningless (its merging term grows as 1/nu)",
            shortest(args.nu),
            2.0 * MIN_PACKING
        );
    }
    let params = LudingParams {
        nu_c: args.nu_c,
        m0: args.m0,
    };
    let henderson = Enskog::henderson(args.nu);
    let luding = Enskog::luding(args.nu, params);
    if args.json {
        let v = json!({
            "nu": args.nu,
            "number_density": helfand_engine::theory::number_density(args.nu),
            "units": "reduced: sigma = m = k_B T = 1",
            "henderson": values(&henderson),
            "luding": values(&luding),
            "luding_params": { "nu_c": params.nu_c, "m0": params.m0 },
        });
        println!("{v}");
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "Enskog theory (first Sonine approximation, d = 2) at nu = {}, reduced units",
        args.nu
    );
    println!("{:<30} {:>14} {:>14}", "", "Henderson g2", "Luding g2L*");
    type Row = (&'static str, fn(&Enskog) -> f64);
    let rows: [Row; 8] = [
        ("contact value g2", |e| e.g2),
        ("Z = P/(n kT)", |e| e.z),
        ("collision rate omega_E", |e| e.collision_rate_per_disk),
        ("mean free time t_E", |e| e.mean_free_time),
        ("self-diffusion D_E", |e| e.diffusion),
        ("shear viscosity eta_E", |e| e.shear_viscosity),
        ("bulk viscosity zeta_E", |e| e.bulk_viscosity),
        ("heat conductivity lambda_E", |e| e.heat_conductivity),
    ];
    for (name, f) in rows {
        println!("{name:<30} {:>14.6} {:>14.6}", f(&henderson), f(&luding));
    }
    println!(
        "* nu_c = {}, m0 = {} (set with --nu-c, --m0)",
        crate::shared::shortest(params.nu_c),
        crate::shared::shortest(params.m0)
    );
    Ok(ExitCode::SUCCESS)
}
