//! Content negotiation (RFC 9110 §12.5.1): a request whose `Accept` allows none of the media
//! types its route offers is answered 406 instead of being ignored. Error documents
//! (`application/problem+json`) are sent whatever the client accepts, as RFC 9457 allows.

use super::error::ApiError;
use axum::extract::{MatchedPath, Request};
use axum::http::{header, HeaderMap};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

/// The media types a route answers with.
pub fn offered(route: &str) -> &'static [&'static str] {
    match route {
        "/v1/jobs/{id}/iterations" => &["application/json", "text/csv"],
        "/v1/jobs/{id}/events" => &["text/event-stream"],
        "/metrics" => &["text/plain"],
        _ => &["application/json"],
    }
}

/// One media range of an `Accept` header with its weight.
struct Range<'a> {
    kind: &'a str,
    subtype: &'a str,
    q: f64,
}

fn ranges(accept: &str) -> impl Iterator<Item = Range<'_>> {
    accept.split(',').filter_map(|item| {
        let mut parts = item.split(';');
        let media = parts.next()?.trim();
        let (kind, subtype) = media.split_once('/')?;
        let mut q = 1.0;
        for p in parts {
            if let Some((k, v)) = p.split_once('=') {
                if k.trim().eq_ignore_ascii_case("q") {
                    q = v.trim().parse().unwrap_or(0.0);
                }
            }
        }
        Some(Range {
            kind: kind.trim(),
            subtype: subtype.trim(),
            q,
        })
    })
}

/// Does the `Accept` header allow `media` (`type/subtype`)? No header allows everything.
pub fn accepts(headers: &HeaderMap, media: &str) -> bool {
    let Some(accept) = headers.get(header::ACCEPT) else {
        return true;
    };
    let Ok(accept) = accept.to_str() else {
        return false;
    };
    if accept.trim().is_empty() {
        return true;
    }
    let (kind, subtype) = media.split_once('/').unwrap_or((media, ""));
    ranges(accept).any(|r| {
        r.q > 0.0
            && (r.kind == "*" || r.kind.eq_ignore_ascii_case(kind))
            && (r.subtype == "*" || r.subtype.eq_ignore_ascii_case(subtype))
    })
}

/// Refuse (406) a request that accepts none of its route's media types.
pub async fn accept(req: Request, next: Next) -> Response {
    if let Some(route) = req.extensions().get::<MatchedPath>() {
        let offers = offered(route.as_str());
        if !offers.iter().any(|m| accepts(req.headers(), m)) {
            let asked: String = req
                .headers()
                .get(header::ACCEPT)
                .and_then(|v| v.to_str().ok())
                .unwrap_or("?")
                .chars()
                .take(100)
                .collect();
            return ApiError::NotAcceptable(asked, offers.join(", ")).into_response();
        }
    }
    next.run(req).await
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::http::HeaderValue;

    fn with(accept: &str) -> HeaderMap {
        let mut h = HeaderMap::new();
        h.insert(header::ACCEPT, HeaderValue::from_str(accept).unwrap());
        h
    }

    #[test]
    fn media_ranges_match_as_rfc_9110_says() {
        assert!(accepts(&HeaderMap::new(), "application/json"));
        assert!(accepts(&with("*/*"), "application/json"));
        assert!(accepts(&with("application/*"), "application/json"));
        assert!(accepts(
            &with("text/html, application/json;q=0.5"),
            "application/json"
        ));
        assert!(!accepts(&with("text/html"), "application/json"));
        assert!(!accepts(&with("application/json;q=0"), "application/json"));
        assert!(accepts(&with("TEXT/CSV"), "text/csv"));
        assert!(!accepts(&with("garbage"), "application/json"));
    }
}
