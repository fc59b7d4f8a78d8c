//! The periodic reconciliation of the registry with a SQLite store compares every subject only
//! when an active model changed since the registry was last in step (at a million subjects the
//! comparison holds the store's only connection for seconds).

#[path = "support/bundles.rs"]
mod bundles;
#[path = "http_support.rs"]
mod support;

use support::*;

async fn import(server: &Server, id: &str) {
    let bundle = bundles::signed(&server.service, &bundles::payload(id, bundles::model_07()));
    import_bundle(server, &bundle).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn reconciling_a_sqlite_store_compares_only_after_a_change() {
    let dir = temp_dir("reconcile");
    let server = Server::start(Options::new(dir.join("gaitkeeper.db")));
    let service = &server.service;
    import(&server, "r1").await;
    service.reconcile_if_changed().await.expect("reconcile");
    assert!(service.registry().get("r1").is_some());

    // The registry loses an entry the store still has. With no change in the store, nothing
    // is compared, so it stays lost...
    assert!(service.registry().remove("r1"));
    service.reconcile_if_changed().await.expect("reconcile");
    assert!(
        service.registry().get("r1").is_none(),
        "compared without a change"
    );
    // ...until any active model changes: then every subject is compared again.
    import(&server, "r2").await;
    service.reconcile_if_changed().await.expect("reconcile");
    assert!(
        service.registry().get("r1").is_some(),
        "not compared after a change"
    );
    assert!(service.registry().get("r2").is_some());
    // The full comparison still finds the lost entry whatever the store says.
    assert!(service.registry().remove("r2"));
    assert_eq!(service.reconcile_registry().await.expect("reconcile"), 1);
    assert!(service.registry().get("r2").is_some());
    server.stop();
}
