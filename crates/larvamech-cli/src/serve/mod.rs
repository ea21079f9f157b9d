//! `larvamech serve`: the explorer in the browser and the JSON API it uses.
//!
//! One page and its assets, embedded in the binary ([`assets`]); a JSON API over the CLI's own
//! config, run and sweep code ([`routes`]); runs and sweeps computed on blocking threads under
//! a bounded number of job slots ([`jobs`]); every request checked against configurable
//! limits ([`limits`]). Loopback only unless `--bind` says otherwise.

mod api;
mod assets;
mod jobs;
mod limits;
mod routes;

use miette::{IntoDiagnostic, Result, miette};
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::process::ExitCode;

/// The options of `larvamech serve`.
#[derive(Debug, Clone, clap::Args)]
pub struct Options {
    /// Port to listen on (0: any free port; the URL printed says which).
    #[arg(long, default_value_t = 8000)]
    pub port: u16,
    /// Address to listen on. Anything but loopback exposes the server to the network.
    #[arg(long, default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    pub bind: IpAddr,
    /// Open the page in the default browser once the server listens.
    #[arg(long)]
    pub open: bool,
    /// What one request may ask for.
    #[command(flatten)]
    pub limits: limits::Limits,
}

/// Runs the server until Ctrl-C.
pub fn serve(opts: Options) -> Result<ExitCode> {
    opts.limits.check()?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        // The executor only moves bytes; simulations run on the blocking pool and rayon.
        .worker_threads(2)
        .enable_all()
        .build()
        .into_diagnostic()?;
    runtime.block_on(listen(opts))
}

async fn listen(opts: Options) -> Result<ExitCode> {
    let addr = SocketAddr::new(opts.bind, opts.port);
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .map_err(|e| miette!("cannot listen on {addr}: {e}"))?;
    let local = listener.local_addr().into_diagnostic()?;
    if !opts.bind.is_loopback() {
        eprintln!(
            "warning: listening on {local}, which is not loopback: anyone who can reach this address can run simulations on this machine"
        );
    }
    let url = match local.ip() {
        ip if ip.is_unspecified() => format!("http://127.0.0.1:{}/", local.port()),
        IpAddr::V6(ip) => format!("http://[{ip}]:{}/", local.port()),
        IpAddr::V4(ip) => format!("http://{ip}:{}/", local.port()),
    };
    // One line that scripts (and the tests) read to find the port.
    println!("larvamech explorer listening on {url}");
    if opts.open
        && let Err(e) = webbrowser::open(&url)
    {
        eprintln!("warning: could not open a browser ({e}); open {url} by hand");
    }
    let jobs = jobs::Jobs::new(opts.limits.clone());
    let app = routes::router(jobs.clone());
    axum::serve(listener, app)
        .with_graceful_shutdown(async move {
            let _ = tokio::signal::ctrl_c().await;
            // Sweeps end, so that their event streams close and the server can stop.
            jobs.cancel_all();
        })
        .await
        .into_diagnostic()?;
    Ok(ExitCode::SUCCESS)
}
