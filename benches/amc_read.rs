//! AMC reading throughput (MB/s of plain AMC text) on the real CMU trials, decompressed into memory
//! first so that only parsing is measured. Run with `cargo bench --bench amc_read`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gaitkeeper::mocap::{ReadOptions, Skeleton, maybe_decompress, parse_amc, read_asf_file};
use std::hint::black_box;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::time::Duration;

struct Trial {
    name: String,
    skeleton: Skeleton,
    text: Vec<u8>,
}

fn subjects_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/cmu/subjects")
}

/// Every shipped trial as plain text, with its subject's skeleton.
fn load_trials() -> Vec<Trial> {
    let mut trials = Vec::new();
    let mut subjects: Vec<PathBuf> = std::fs::read_dir(subjects_dir())
        .expect("data/cmu/subjects")
        .map(|entry| entry.expect("dir entry").path())
        .collect();
    subjects.sort();
    for subject in subjects {
        let id = subject.file_name().unwrap().to_string_lossy().into_owned();
        let skeleton = read_asf_file(&subject.join(format!("{id}.asf")), &ReadOptions::default())
            .expect("skeleton");
        let mut files: Vec<PathBuf> = std::fs::read_dir(&subject)
            .expect("subject dir")
            .map(|entry| entry.expect("dir entry").path())
            .filter(|path| path.to_string_lossy().ends_with(".amc.gz"))
            .collect();
        files.sort();
        for file in files {
            let mut text = Vec::new();
            let reader = std::io::BufReader::new(std::fs::File::open(&file).expect("amc"));
            maybe_decompress(reader)
                .expect("gzip")
                .read_to_end(&mut text)
                .expect("amc text");
            let name = file
                .file_name()
                .unwrap()
                .to_string_lossy()
                .replace(".amc.gz", "");
            trials.push(Trial {
                name,
                skeleton: skeleton.clone(),
                text,
            });
        }
    }
    trials
}

fn amc_read(c: &mut Criterion) {
    let trials = load_trials();
    let options = ReadOptions::default();
    let mut group = c.benchmark_group("amc_read");
    group
        .sample_size(20)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));

    for name in ["07_01", "35_01"] {
        let trial = trials.iter().find(|t| t.name == name).expect("trial");
        group.throughput(Throughput::Bytes(trial.text.len() as u64));
        group.bench_function(name, |b| {
            b.iter(|| {
                parse_amc(black_box(trial.text.as_slice()), &trial.skeleton, &options)
                    .expect("parses")
            })
        });
    }

    let total: u64 = trials.iter().map(|t| t.text.len() as u64).sum();
    group.throughput(Throughput::Bytes(total));
    group.bench_function(format!("all_{}_trials", trials.len()), |b| {
        b.iter(|| {
            for trial in &trials {
                black_box(
                    parse_amc(black_box(trial.text.as_slice()), &trial.skeleton, &options)
                        .expect("parses"),
                );
            }
        })
    });
    group.finish();
}

criterion_group!(benches, amc_read);
criterion_main!(benches);
