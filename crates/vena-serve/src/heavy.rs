//! The requests that cost memory in proportion to a trial or an image (an export, the samples,
//! the overlay, Table 2, a start that loads a vein image): at most [`MAX_HEAVY`] at once; past
//! it the answer is 503 with `Retry-After`, at once, instead of one more copy of a trial in
//! memory. A request's slot is held until its answer's body has been sent (or dropped).

use std::sync::Arc;

use axum::body::Body;
use axum::extract::{Request, State};
use axum::http::{StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use futures_util::StreamExt as _;
use tokio::sync::{OwnedSemaphorePermit, Semaphore};

/// Heavy requests served at once.
pub const MAX_HEAVY: usize = 2;

/// The seconds a client is told to wait past the limit.
pub const RETRY_AFTER_S: u64 = 1;

/// The slots of the heavy requests.
#[derive(Clone, Debug)]
pub struct Heavy(Arc<Semaphore>);

impl Default for Heavy {
    fn default() -> Self {
        Self::new(MAX_HEAVY)
    }
}

impl Heavy {
    /// `slots` heavy requests at once.
    pub fn new(slots: usize) -> Self {
        Self(Arc::new(Semaphore::new(slots)))
    }

    /// A slot, or the 503 answer when all are taken.
    fn enter(&self) -> Result<OwnedSemaphorePermit, Response> {
        Arc::clone(&self.0).try_acquire_owned().map_err(|_| busy())
    }
}

/// The answer past the limit.
fn busy() -> Response {
    (
        [(header::RETRY_AFTER, RETRY_AFTER_S.to_string())],
        crate::api::ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            format!(
                "busy: at most {MAX_HEAVY} exports, sample reads, overlays or starts at once; \
                 retry after {RETRY_AFTER_S} s"
            ),
        ),
    )
        .into_response()
}

/// The middleware of the heavy routes.
pub async fn limit(State(heavy): State<Heavy>, request: Request, next: Next) -> Response {
    let permit = match heavy.enter() {
        Ok(p) => p,
        Err(answer) => return answer,
    };
    let (parts, body) = next.run(request).await.into_parts();
    // The slot goes with the body: released once it has been sent or dropped.
    let stream = body.into_data_stream().map(move |chunk| {
        let _slot = &permit;
        chunk
    });
    Response::from_parts(parts, Body::from_stream(stream))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests: a panic is a failure
mod tests {
    use super::*;

    #[test]
    fn past_the_limit_the_answer_is_503_with_retry_after() {
        let heavy = Heavy::new(2);
        let a = heavy.enter().unwrap();
        let _b = heavy.enter().unwrap();
        let refused = heavy.enter().unwrap_err();
        assert_eq!(refused.status(), StatusCode::SERVICE_UNAVAILABLE);
        assert_eq!(refused.headers()[header::RETRY_AFTER], "1");
        // A slot freed is taken again.
        drop(a);
        assert!(heavy.enter().is_ok());
    }
}
