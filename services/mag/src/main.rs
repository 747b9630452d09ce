//! The mag driver process. `main` only parses its arguments and calls [`run`].

use strapnav_node::Sensor;

/// Publish the mag stream of the run described by the run file.
pub fn run(args: &strapnav_service::Args) -> anyhow::Result<()> {
    let spec = args.spec()?;
    strapnav_node::driver::run(&spec, Sensor::Mag, &args.name)?;
    Ok(())
}

fn main() -> std::process::ExitCode {
    strapnav_service::main("mag", run)
}
