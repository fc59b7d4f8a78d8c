//! The first start of an empty deployment: an admin key made once, so the console can be used.

use super::error::ServiceError;
use super::{NewKey, Scope, Service};

impl Service {
    /// Makes an admin key when the store holds no key and no subject (a first start without
    /// `GAITKEEPER_ADMIN_KEY`), and returns it for the caller to show once; `None` otherwise, so
    /// a later start never makes or shows one.
    pub async fn first_start_key(&self) -> Result<Option<NewKey>, ServiceError> {
        if !self.keys().is_empty() || !self.store().subjects_page(None, 1).await?.is_empty() {
            return Ok(None);
        }
        let key = self
            .keys()
            .create(self.store(), "first start", &[Scope::Admin])
            .await?;
        self.audit(
            "first-start",
            "key.create",
            None,
            None,
            &format!("key={}", key.info.id),
        )
        .await;
        Ok(Some(key))
    }
}
