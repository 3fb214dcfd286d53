//! Coordination on toy scenes.
