//! One client connection's transport, guarded: a connection that makes no progress for too long
//! (nothing read or written while waiting to read, or a write the client does not take) is
//! closed, so idle, half-sent and never-read connections cannot pile up. hyper's own answers to
//! requests it cannot parse (400, 414, 431, sent with an empty body) are rewritten as
//! problem+json like every other error.

use super::error::{PROBLEM_JSON, Problem};
use axum::http::StatusCode;
use std::future::Future;
use std::io;
use std::pin::Pin;
use std::task::{Context, Poll, ready};
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::time::{Instant, Sleep};

/// How long a connection may stall.
#[derive(Debug, Clone, Copy)]
pub struct Stalls {
    /// No byte read or written while waiting to read.
    pub idle: Duration,
    /// A write the client does not take.
    pub write: Duration,
}

/// A transport that fails with [`io::ErrorKind::TimedOut`] once it stalls (see [`Stalls`]).
pub struct GuardedIo<T> {
    inner: T,
    stalls: Stalls,
    last_progress: Instant,
    read_timer: Option<Pin<Box<Sleep>>>,
    write_timer: Option<Pin<Box<Sleep>>>,
    /// A rewritten response being written in place of hyper's: bytes, how far, and how many
    /// bytes of hyper's buffer it stands for.
    rewrite: Option<(Vec<u8>, usize, usize)>,
}

impl<T> GuardedIo<T> {
    /// Guards `inner`.
    pub fn new(inner: T, stalls: Stalls) -> GuardedIo<T> {
        GuardedIo {
            inner,
            stalls,
            last_progress: Instant::now(),
            read_timer: None,
            write_timer: None,
            rewrite: None,
        }
    }
}

fn timed_out(what: &str) -> io::Error {
    io::Error::new(
        io::ErrorKind::TimedOut,
        format!("the client stalled ({what})"),
    )
}

/// Polls a timer that fires at `deadline`, arming or moving it; whether it fired.
fn expired(timer: &mut Option<Pin<Box<Sleep>>>, deadline: Instant, cx: &mut Context<'_>) -> bool {
    let sleep = timer.get_or_insert_with(|| Box::pin(tokio::time::sleep_until(deadline)));
    if sleep.deadline() != deadline {
        sleep.as_mut().reset(deadline);
    }
    sleep.as_mut().poll(cx).is_ready()
}

/// After a pending write: starts the stall timer if this is the first pending write since the
/// last progress, and says whether it ran out.
fn write_stalled(
    timer: &mut Option<Pin<Box<Sleep>>>,
    limit: Duration,
    cx: &mut Context<'_>,
) -> bool {
    let sleep = timer.get_or_insert_with(|| Box::pin(tokio::time::sleep(limit)));
    sleep.as_mut().poll(cx).is_ready()
}

/// The status of a response hyper wrote by itself for a request it could not parse: a 400, 414
/// or 431 head with `content-length: 0` and no content type (every answer of the application
/// carries problem+json).
fn automatic_error(buf: &[u8]) -> Option<StatusCode> {
    let status = match buf.get(..13)? {
        b"HTTP/1.1 400 " | b"HTTP/1.0 400 " => StatusCode::BAD_REQUEST,
        b"HTTP/1.1 414 " | b"HTTP/1.0 414 " => StatusCode::URI_TOO_LONG,
        b"HTTP/1.1 431 " | b"HTTP/1.0 431 " => StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE,
        _ => return None,
    };
    let end = buf.windows(4).position(|w| w == b"\r\n\r\n")?;
    let head = String::from_utf8_lossy(&buf[..end]).to_ascii_lowercase();
    (head.contains("\r\ncontent-length: 0") && !head.contains("\r\ncontent-type:"))
        .then_some(status)
}

/// The problem+json response standing in for hyper's bodiless one.
fn problem_response(status: StatusCode) -> Vec<u8> {
    let detail = match status {
        StatusCode::URI_TOO_LONG => "the request line is too long",
        StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE => "the request's headers are too large",
        _ => "the request is not valid HTTP/1.1",
    };
    let request_id = crate::service::random_hex(16);
    let mut problem = Problem::for_status(status).detail(detail);
    problem.request_id = Some(request_id.clone());
    let body = serde_json::to_vec(&problem).unwrap_or_default();
    let mut out = format!(
        "HTTP/1.1 {} {}\r\ncontent-type: {PROBLEM_JSON}\r\ncontent-length: {}\r\n\
         connection: close\r\ncache-control: no-store\r\nx-content-type-options: nosniff\r\n\
         x-request-id: {request_id}\r\n\r\n",
        status.as_u16(),
        status.canonical_reason().unwrap_or(""),
        body.len()
    )
    .into_bytes();
    out.extend_from_slice(&body);
    out
}

impl<T: AsyncRead + AsyncWrite + Unpin> GuardedIo<T> {
    /// Writes the pending rewrite; ready with the length of hyper's buffer once all is out.
    fn drain_rewrite(&mut self, cx: &mut Context<'_>) -> Poll<io::Result<Option<usize>>> {
        while let Some((bytes, written, stands_for)) = &mut self.rewrite {
            if *written == bytes.len() {
                let stands_for = *stands_for;
                self.rewrite = None;
                return Poll::Ready(Ok(Some(stands_for)));
            }
            match Pin::new(&mut self.inner).poll_write(cx, &bytes[*written..]) {
                Poll::Ready(Ok(0)) => return Poll::Ready(Err(io::ErrorKind::WriteZero.into())),
                Poll::Ready(Ok(n)) => {
                    *written += n;
                    self.last_progress = Instant::now();
                    self.write_timer = None;
                }
                Poll::Ready(Err(error)) => return Poll::Ready(Err(error)),
                Poll::Pending => {
                    return if write_stalled(&mut self.write_timer, self.stalls.write, cx) {
                        Poll::Ready(Err(timed_out("write")))
                    } else {
                        Poll::Pending
                    };
                }
            }
        }
        Poll::Ready(Ok(None))
    }
}

impl<T: AsyncRead + AsyncWrite + Unpin> AsyncRead for GuardedIo<T> {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let this = &mut *self;
        let before = buf.filled().len();
        match Pin::new(&mut this.inner).poll_read(cx, buf) {
            Poll::Ready(result) => {
                if buf.filled().len() > before {
                    this.last_progress = Instant::now();
                }
                this.read_timer = None;
                Poll::Ready(result)
            }
            Poll::Pending => {
                let deadline = this.last_progress + this.stalls.idle;
                if expired(&mut this.read_timer, deadline, cx) {
                    return Poll::Ready(Err(timed_out("idle")));
                }
                Poll::Pending
            }
        }
    }
}

impl<T: AsyncRead + AsyncWrite + Unpin> AsyncWrite for GuardedIo<T> {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        let this = &mut *self;
        if this.rewrite.is_none()
            && let Some(status) = automatic_error(buf)
        {
            this.rewrite = Some((problem_response(status), 0, buf.len()));
        }
        if this.rewrite.is_some() {
            return match ready!(this.drain_rewrite(cx)) {
                Ok(Some(stands_for)) => Poll::Ready(Ok(stands_for)),
                Ok(None) => Poll::Ready(Ok(buf.len())),
                Err(error) => Poll::Ready(Err(error)),
            };
        }
        match Pin::new(&mut this.inner).poll_write(cx, buf) {
            Poll::Ready(Ok(n)) => {
                if n > 0 {
                    this.last_progress = Instant::now();
                }
                this.write_timer = None;
                Poll::Ready(Ok(n))
            }
            Poll::Ready(Err(error)) => Poll::Ready(Err(error)),
            Poll::Pending => {
                if write_stalled(&mut this.write_timer, this.stalls.write, cx) {
                    Poll::Ready(Err(timed_out("write")))
                } else {
                    Poll::Pending
                }
            }
        }
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let this = &mut *self;
        if this.rewrite.is_some() {
            ready!(this.drain_rewrite(cx))?;
        }
        Pin::new(&mut this.inner).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let this = &mut *self;
        if this.rewrite.is_some() {
            ready!(this.drain_rewrite(cx))?;
        }
        Pin::new(&mut this.inner).poll_shutdown(cx)
    }

    fn is_write_vectored(&self) -> bool {
        // hyper then writes each response head in one buffer, which the rewrite needs.
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_bodiless_automatic_errors_are_rewritten() {
        let hyper =
            b"HTTP/1.1 431 Request Header Fields Too Large\r\ncontent-length: 0\r\ndate: x\r\n\r\n";
        assert_eq!(
            automatic_error(hyper),
            Some(StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE)
        );
        let ours = b"HTTP/1.1 400 Bad Request\r\ncontent-type: application/problem+json\r\ncontent-length: 0\r\n\r\n";
        assert_eq!(automatic_error(ours), None);
        assert_eq!(
            automatic_error(b"HTTP/1.1 200 OK\r\ncontent-length: 0\r\n\r\n"),
            None
        );
        let rewritten = String::from_utf8(problem_response(StatusCode::URI_TOO_LONG)).unwrap();
        assert!(rewritten.starts_with("HTTP/1.1 414 URI Too Long\r\n"));
        assert!(rewritten.contains("urn:gaitkeeper:problem:"));
    }
}
