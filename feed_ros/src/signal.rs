//! The shutdown future: SIGINT or SIGTERM.

/// Which signal ended the node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signal {
    Interrupt,
    Terminate,
}

/// A future that resolves at the first SIGINT or SIGTERM. The handlers are installed when this
/// function is called (from then on the signals no longer kill the process), so call it before
/// the node loop and await the future in a `select!` beside it. Needs a tokio runtime; errors
/// only if the handlers cannot be installed.
pub fn shutdown_signal() -> std::io::Result<impl std::future::Future<Output = Signal> + Send + 'static> {
    use tokio::signal::unix::{signal, SignalKind};
    let mut int = signal(SignalKind::interrupt())?;
    let mut term = signal(SignalKind::terminate())?;
    Ok(async move {
        tokio::select! {
            _ = int.recv() => Signal::Interrupt,
            _ = term.recv() => Signal::Terminate,
        }
    })
}
