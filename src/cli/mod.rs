//! Command-line parsing and dispatch; each subcommand lives in its own file.

mod convert;
mod eval;
mod features_csv;
mod gen_eval;
mod gen_eval_viewer;
mod generate;
mod identify;
mod input;
mod inspect;
mod keys;
mod score;
mod serve;
mod train;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Recognise people by the way they walk, and generate new walks in their style.
#[derive(Debug, Parser)]
#[command(name = "gaitkeeper", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Summarise an AMC motion read against its ASF skeleton.
    Inspect(inspect::InspectArgs),
    /// Convert an AMC motion to BVH, joint-position JSON/NDJSON, or AMC.
    Convert(convert::ConvertArgs),
    /// Train one subject's gait model from walks (or a plain feature matrix).
    Train(train::TrainArgs),
    /// Log-likelihood of a walk under one or more models.
    Score(score::ScoreArgs),
    /// Who is this walk? Ranks a directory of models and decides match or unknown.
    Identify(identify::IdentifyArgs),
    /// Run the evaluation protocols over a manifest and write a report folder.
    Eval(eval::EvalArgs),
    /// Generate a new walk in a subject's style (AMC, BVH or joint positions).
    Generate(generate::GenerateArgs),
    /// Compare real walks, the paper's generator and ours on every generation metric.
    GenEval(gen_eval::GenEvalArgs),
    /// Run the HTTP service.
    Serve(serve::ServeArgs),
    /// Manage API keys in the service's store.
    Keys(keys::KeysArgs),
    /// Print the OpenAPI document the service serves (`gaitkeeper openapi > openapi.yaml`).
    Openapi(serve::OpenApiArgs),
}

/// Whether `error` was caused by writing to a pipe whose reader has closed it.
fn is_broken_pipe(error: &anyhow::Error) -> bool {
    error.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// Parses the command line, runs the command, and maps failure to exit code 1 (a closed output
/// pipe is not a failure).
pub fn run() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect(args) => inspect::run(&args),
        Command::Convert(args) => convert::run(&args),
        Command::Train(args) => train::run(&args),
        Command::Score(args) => score::run(&args),
        Command::Identify(args) => identify::run(&args),
        Command::Eval(args) => eval::run(&args),
        Command::GenEval(args) => gen_eval::run(&args),
        Command::Generate(args) => generate::run(&args),
        Command::Serve(args) => serve::run(&args),
        Command::Keys(args) => keys::run(&args),
        Command::Openapi(args) => serve::run_openapi(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // The reader went away (`gaitkeeper convert … | head`): a normal end for a CLI.
        Err(error) if is_broken_pipe(&error) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {}", error_message(&error));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes joined by `: `, leaving out a cause whose text the message already
/// ends with (many of our errors print their source in their own message).
fn error_message(error: &anyhow::Error) -> String {
    let mut message = String::new();
    for cause in error.chain() {
        let text = cause.to_string();
        if message.is_empty() {
            message = text;
        } else if !message.ends_with(&text) {
            message = format!("{message}: {text}");
        }
    }
    message
}

#[cfg(test)]
mod tests {
    use super::error_message;

    #[test]
    fn a_cause_already_in_the_message_is_not_repeated() {
        let inner = std::io::Error::other("disk full");
        let repeated = anyhow::Error::new(inner).context("writing m.json: disk full");
        assert_eq!(error_message(&repeated), "writing m.json: disk full");
        let added = anyhow::anyhow!("disk full").context("writing m.json");
        assert_eq!(error_message(&added), "writing m.json: disk full");
    }
}
