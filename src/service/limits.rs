//! Back-pressure: per-key rate limits (token buckets) and the bounded CPU pool.

use super::error::ServiceError;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Instant;
use tokio::sync::Semaphore;

/// Most buckets a limiter keeps (keys or client addresses); beyond it, refilled ones are dropped.
const MAX_BUCKETS: usize = 50_000;

/// Token buckets per key: `rate_per_s` sustained, `burst` at once.
#[derive(Debug)]
pub struct RateLimiter {
    rate_per_s: f64,
    burst: f64,
    buckets: Mutex<HashMap<String, (f64, Instant)>>,
}

impl RateLimiter {
    /// A limiter; a rate of 0 disables it.
    pub fn new(rate_per_s: f64, burst: u32) -> RateLimiter {
        RateLimiter {
            rate_per_s,
            burst: f64::from(burst.max(1)),
            buckets: Mutex::new(HashMap::new()),
        }
    }

    /// Whether `key` has a token left (without taking it).
    pub fn has_token(&self, key: &str) -> bool {
        if self.rate_per_s <= 0.0 {
            return true;
        }
        let buckets = self.buckets.lock().unwrap_or_else(|e| e.into_inner());
        buckets.get(key).is_none_or(|(tokens, last)| {
            tokens + last.elapsed().as_secs_f64() * self.rate_per_s >= 1.0
        })
    }

    /// Takes one token for `key`, or says how long to wait.
    pub fn check(&self, key: &str) -> Result<(), ServiceError> {
        if self.rate_per_s <= 0.0 {
            return Ok(());
        }
        let now = Instant::now();
        let mut buckets = self.buckets.lock().unwrap_or_else(|e| e.into_inner());
        if buckets.len() >= MAX_BUCKETS && !buckets.contains_key(key) {
            // Forget the buckets that have refilled (they hold no information); if every one is
            // still draining, the oldest half goes.
            let full = self.burst;
            let rate = self.rate_per_s;
            buckets.retain(|_, (tokens, last)| {
                *tokens + now.duration_since(*last).as_secs_f64() * rate < full
            });
            if buckets.len() >= MAX_BUCKETS {
                let mut ages: Vec<Instant> = buckets.values().map(|(_, last)| *last).collect();
                ages.sort();
                let cut = ages[ages.len() / 2];
                buckets.retain(|_, (_, last)| *last > cut);
            }
        }
        let (tokens, last) = buckets.entry(key.to_string()).or_insert((self.burst, now));
        let refill = now.duration_since(*last).as_secs_f64() * self.rate_per_s;
        *tokens = (*tokens + refill).min(self.burst);
        *last = now;
        if *tokens >= 1.0 {
            *tokens -= 1.0;
            Ok(())
        } else {
            let wait = (1.0 - *tokens) / self.rate_per_s;
            Err(ServiceError::RateLimited {
                retry_after_s: wait.ceil().max(1.0) as u64,
            })
        }
    }
}

/// A bounded pool for CPU-heavy work: `workers` run at once on blocking threads, up to `queue`
/// more wait; beyond that callers get [`ServiceError::Saturated`] at once.
#[derive(Debug, Clone)]
pub struct CpuPool {
    admitted: Arc<Semaphore>,
    running: Arc<Semaphore>,
    retry_after_s: u64,
    name: &'static str,
}

impl CpuPool {
    /// A pool of `workers` threads and `queue` waiting places.
    pub fn new(name: &'static str, workers: usize, queue: usize, retry_after_s: u64) -> CpuPool {
        let workers = workers.max(1);
        CpuPool {
            admitted: Arc::new(Semaphore::new(workers + queue)),
            running: Arc::new(Semaphore::new(workers)),
            retry_after_s,
            name,
        }
    }

    /// Takes a place in the pool now, or fails with [`ServiceError::Saturated`].
    pub fn admit(&self) -> Result<Admission, ServiceError> {
        match self.admitted.clone().try_acquire_owned() {
            Ok(permit) => Ok(Admission {
                _admitted: permit,
                pool: self.clone(),
            }),
            Err(_) => {
                metrics::counter!("gaitkeeper_cpu_rejected_total", "pool" => self.name)
                    .increment(1);
                Err(ServiceError::Saturated {
                    retry_after_s: self.retry_after_s,
                })
            }
        }
    }

    /// Runs `work` on a blocking thread once a worker is free.
    pub async fn run<T, F>(&self, work: F) -> Result<T, ServiceError>
    where
        T: Send + 'static,
        F: FnOnce() -> T + Send + 'static,
    {
        self.admit()?.run(work).await
    }

    /// Requests admitted and not finished.
    pub fn in_flight(&self, capacity: usize) -> usize {
        capacity.saturating_sub(self.admitted.available_permits())
    }
}

/// A place in a [`CpuPool`], held until the work finishes.
#[derive(Debug)]
pub struct Admission {
    _admitted: tokio::sync::OwnedSemaphorePermit,
    pool: CpuPool,
}

impl Admission {
    /// Waits for a worker, then runs `work` on a blocking thread.
    pub async fn run<T, F>(self, work: F) -> Result<T, ServiceError>
    where
        T: Send + 'static,
        F: FnOnce() -> T + Send + 'static,
    {
        let running = self
            .pool
            .running
            .clone()
            .acquire_owned()
            .await
            .map_err(|_| ServiceError::Internal("cpu pool closed".into()))?;
        let started = Instant::now();
        let result = tokio::task::spawn_blocking(move || {
            let _running = running;
            work()
        })
        .await
        .map_err(|e| ServiceError::Internal(format!("cpu task failed: {e}")))?;
        metrics::histogram!("gaitkeeper_cpu_seconds", "pool" => self.pool.name)
            .record(started.elapsed().as_secs_f64());
        Ok(result)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bucket_refuses_after_burst() {
        let limiter = RateLimiter::new(1.0, 2);
        assert!(limiter.check("k").is_ok());
        assert!(limiter.check("k").is_ok());
        match limiter.check("k") {
            Err(ServiceError::RateLimited { retry_after_s }) => assert!(retry_after_s >= 1),
            other => panic!("expected a rate limit, got {other:?}"),
        }
        assert!(limiter.check("other").is_ok());
        assert!(!limiter.has_token("k") && limiter.has_token("other"));
    }

    #[test]
    fn buckets_stay_bounded() {
        let limiter = RateLimiter::new(1000.0, 2);
        for i in 0..(MAX_BUCKETS + 10) {
            limiter.check(&i.to_string()).ok();
        }
        let kept = limiter.buckets.lock().map(|b| b.len()).unwrap_or(0);
        assert!(kept <= MAX_BUCKETS, "{kept}");
    }

    #[tokio::test]
    async fn pool_rejects_beyond_its_queue() {
        let pool = CpuPool::new("test", 1, 0, 3);
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let busy = pool.clone();
        let first = tokio::spawn(async move { busy.run(move || rx.recv().ok()).await });
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
        assert!(matches!(
            pool.run(|| ()).await,
            Err(ServiceError::Saturated { retry_after_s: 3 })
        ));
        tx.send(()).ok();
        assert!(first.await.is_ok());
    }
}
