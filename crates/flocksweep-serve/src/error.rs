//! The server's errors: those that stop it from starting ([`ServeError`]) and those a
//! request gets back ([`ApiError`], a status and a message).

use std::net::SocketAddr;
use std::path::PathBuf;

use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};

/// Why the server did not start or stopped.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// A folder to serve is not there.
    #[error("{path}: {problem}")]
    Root {
        /// The folder given.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// The replay cache folder cannot be made.
    #[error("{path}: cannot make the replay cache folder: {error}")]
    Cache {
        /// The folder.
        path: PathBuf,
        /// The error.
        error: std::io::Error,
    },
    /// The replay cache folder is not safe to use: a symlink, not a folder, another user's,
    /// open to others, or inside a folder served (or one inside it); or there is no default.
    #[error("{path}: {problem}")]
    UnsafeCache {
        /// The folder.
        path: PathBuf,
        /// What is wrong and what to do.
        problem: String,
    },
    /// The token given is empty or not made of URL-safe characters, or none could be drawn.
    #[error("{0}")]
    Token(String),
    /// A name given with `--allow-host` is not a host name.
    #[error("--allow-host {name:?}: {problem}")]
    AllowHost {
        /// The name given.
        name: String,
        /// What is wrong.
        problem: String,
    },
    /// The address cannot be bound.
    #[error("cannot listen on {addr}: {error}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// The error.
        error: std::io::Error,
    },
    /// The async runtime did not start.
    #[error("cannot start the server's runtime: {0}")]
    Runtime(std::io::Error),
    /// Serving failed.
    #[error("serving failed: {0}")]
    Serve(std::io::Error),
}

/// What a request gets back when it cannot be answered: a status and a plain-text message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct ApiError {
    pub(crate) status: StatusCode,
    pub(crate) message: String,
}

impl ApiError {
    pub(crate) fn new(status: StatusCode, message: impl Into<String>) -> ApiError {
        ApiError {
            status,
            message: message.into(),
        }
    }

    pub(crate) fn not_found(message: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::NOT_FOUND, message)
    }

    pub(crate) fn bad_request(message: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::BAD_REQUEST, message)
    }

    pub(crate) fn internal(message: impl Into<String>) -> ApiError {
        ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, message)
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (
            self.status,
            [("content-type", "text/plain; charset=utf-8")],
            format!("{}\n", self.message),
        )
            .into_response()
    }
}
