//! The one integration-test binary. Table of contents:
