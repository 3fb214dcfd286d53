//! Progress reporting from library code: a trait the caller implements (as rapier's
//! `EventHandler`). Library code only reports how far it has got; it never draws. The bars on
//! stderr are `commands::progress`.

/// Told how far a long computation has got.
pub trait Progress {
    /// `done` of `total` units are finished. Called from the thread that started the work, a
    /// few times a second while it runs; `done` never decreases and never exceeds `total`.
    fn advance(&mut self, done: u64, total: u64);
}

/// Reports nowhere.
impl Progress for () {
    fn advance(&mut self, _done: u64, _total: u64) {}
}
