//! `gaitkeeper keys`: create, list and revoke API keys directly in the store (the first admin key
//! comes from here, or from `GAITKEEPER_ADMIN_KEY` at first start), and print the bundle signing
//! key for deployments that should trust this one's exports. It opens the store only: no job
//! worker, so running it against a shared database never claims a training job.

use super::serve::DataArgs;
use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use gaitkeeper::service::{Scope, Service, ServiceConfig, rfc3339};

/// Arguments of `keys`.
#[derive(Debug, Args)]
pub struct KeysArgs {
    #[command(subcommand)]
    command: KeysCommand,
    #[command(flatten)]
    data: DataArgs,
}

#[derive(Debug, Subcommand)]
enum KeysCommand {
    /// Create a key and print it once.
    Create {
        /// Scopes: admin, enroll, identify, generate, read (repeat or comma-separate).
        #[arg(long = "scope", value_delimiter = ',', required = true)]
        scopes: Vec<String>,
        /// A label for the key's holder.
        #[arg(long, default_value = "cli")]
        name: String,
    },
    /// List keys (never their secrets).
    List,
    /// Revoke a key by id.
    Revoke {
        /// The key id (the part after `gk_`).
        id: String,
    },
    /// Print this deployment's bundle signing key (`<id>:<hex>`, a secret): another deployment
    /// lists it in `GAITKEEPER_TRUSTED_BUNDLE_KEYS` to import this one's exports.
    BundleKey,
}

/// Runs a `keys` subcommand.
pub fn run(args: &KeysArgs) -> Result<()> {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    runtime.block_on(async {
        let config = ServiceConfig {
            workers: false,
            ..ServiceConfig::new(args.data.url()?)
        };
        let service = Service::open(config)
            .await
            .context("cannot open the store")?;
        let store = service.store();
        match &args.command {
            KeysCommand::Create { scopes, name } => {
                let mut parsed = Vec::new();
                for scope in scopes {
                    match Scope::parse(scope.trim()) {
                        Some(scope) => parsed.push(scope),
                        None => bail!(
                            "unknown scope `{scope}` (expected admin, enroll, identify, generate, read)"
                        ),
                    }
                }
                let key = service.keys().create(store, name, &parsed).await?;
                service
                    .audit("cli", "key.create", None, None, &format!("key={}", key.info.id))
                    .await;
                eprintln!("key {} created; it is shown only this once:", key.info.id);
                println!("{}", key.secret);
            }
            KeysCommand::List => {
                for key in service.keys().list() {
                    let scopes: Vec<&str> = key.scopes.iter().map(|s| s.as_str()).collect();
                    let state = match (key.revoked_at, key.expires_at) {
                        (Some(at), _) => format!("revoked {}", rfc3339(at)),
                        (None, Some(at)) => format!("expires {}", rfc3339(at)),
                        (None, None) => "active".into(),
                    };
                    println!("{}\t{}\t{}\t{}", key.id, key.name, scopes.join(","), state);
                }
            }
            KeysCommand::Revoke { id } => {
                service.keys().revoke(store, id).await?;
                service
                    .audit("cli", "key.revoke", None, None, &format!("key={id}"))
                    .await;
                eprintln!("key {id} revoked");
            }
            KeysCommand::BundleKey => {
                println!("{}", service.bundle_keys().signing().to_text());
            }
        }
        service.close().await;
        Ok(())
    })
}
