//! serve: the interactive design page of `flexloop serve` — a design, its
//! loops over the uncertainty box and its certificate, updated while a
//! controller parameter is dragged.
//!
//! Data flows one way: [`workbench`] (the loaded result, its structure and
//! box; the result with the controller at other parameter values) →
//! [`live`] (what the page shows, computed by the design and report crates'
//! own functions, so every number equals the command line's; curves
//! [`thin`]ned to what a screen shows) and
//! [`downloads`] (result file and exports) → [`http`] (routes, JSON) → the
//! page ([`assets`]: HTML, script and style compiled in). [`job`] runs a
//! design from the page and keeps its progress.
//!
//! # Endpoints
//! | request | answer |
//! |---|---|
//! | `GET /`, `/app.js`, `/plot.js`, `/style.css` | the page |
//! | `GET /api/state` | source, structure, parameters (name, symbol, unit, bounds, log scale), values, box, requirements |
//! | `POST /api/evaluate {"values": [...]}` | [`live::View`]: per-model margins and steps, the 12 × 12 grid check, the figures |
//! | `POST /api/prove {"values"}` | [`live::Proof`]: "proved" / "violated" / "undecided" per requirement |
//! | `POST /api/arm {"values"}` | [`live::ArmView`]: the nonlinear arm's planned move or steps |
//! | `POST /api/certify {"values"}` | [`live::Certification`]: the refined grid, the proof, the nonlinear arm |
//! | `POST /api/design` | starts the design (202; 409 while one runs) |
//! | `GET /api/design/events?seen=N` | its progress as server-sent events: `progress`, then `done` (the new state) or `failed` |
//! | `POST /api/download/result {"values"}` | the result file |
//! | `POST /api/download/export {"values", "format", "numeric", "ts_s"}` | an export; `X-Flexloop-Warning` when its check fails |
//!
//! Errors are `{"error": "..."}` with status 400 (naming the field and the
//! value), 403 (a Host other than the loopback address on a loopback
//! server), 404, 409 or 500.

pub mod assets;
pub mod downloads;
pub mod http;
pub mod job;
pub mod live;
pub mod thin;
pub mod workbench;

pub use http::{bind, App, Server};
pub use workbench::{Origin, Workbench};
