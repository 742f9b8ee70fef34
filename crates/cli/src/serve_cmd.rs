//! `flexloop serve`: the interactive design page (the `serve` crate) on a
//! local port until Ctrl-C.

use crate::args::ServeArgs;
use crate::{files, CliError};
use design::DesignFile;
use serve::{Origin, Workbench};
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::sync::Arc;

pub fn run(a: &ServeArgs) -> Result<(), CliError> {
    let name = |p: &std::path::Path| p.display().to_string();
    let is_result = |p: &std::path::Path| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let wb = match &a.file {
        Some(p) if is_result(p) => {
            let text = files::read_text(p)?;
            let design = a.design.as_ref().map(|d| files::read_design_file(d)).transpose()?;
            Workbench::from_result(&name(p), &text, design, Origin::Result)
        }
        Some(p) => {
            if a.design.is_some() {
                return Err(CliError::input(format!(
                    "--design: only with a RESULT.json ({} is a design file)",
                    p.display()
                )));
            }
            Workbench::from_design(&name(p), files::read_design_file(p)?)
        }
        None => Workbench::from_design("designs/paper-robust.toml (built in)", DesignFile::paper_robust()),
    }
    .map_err(CliError::input)?;
    let origin = wb.origin;
    let source = wb.source.clone();
    let ip = a.listen.unwrap_or(IpAddr::V4(Ipv4Addr::LOCALHOST));
    let app = serve::App::new(wb);
    let server = Arc::new(serve::bind(SocketAddr::new(ip, a.port), app.clone()).map_err(CliError::input)?);
    // A design file alone: its design starts at once, the page shows it run.
    if origin == Origin::StartingPoint {
        app.start_design().map_err(CliError::input)?;
    }
    crate::outln!("flexloop serve: {source} on http://{}/ (Ctrl-C stops)", server.addr());
    std::io::Write::flush(&mut std::io::stdout()).ok();
    // Ctrl-C stops the server (the requests being answered finish); a
    // second one exits at once, a design still running or not.
    let stopper = server.clone();
    let presses = std::sync::atomic::AtomicUsize::new(0);
    ctrlc::set_handler(move || {
        if presses.fetch_add(1, std::sync::atomic::Ordering::SeqCst) == 0 {
            stopper.stop();
        } else {
            std::process::exit(130);
        }
    })
    .map_err(|e| CliError::input(format!("cannot install the Ctrl-C handler: {e}")))?;
    server.run();
    crate::outln!("flexloop serve: stopped");
    Ok(())
}
