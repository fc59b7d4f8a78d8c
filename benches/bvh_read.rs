//! BVH reading throughput (MB/s of plain BVH text) on Hahne's conversions of the shipped CMU
//! trials, decompressed into memory first so that only parsing is measured; `07_01_to_rig` adds the
//! conversion to a skeleton and motion. Run with `cargo bench --bench bvh_read`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gaitkeeper::mocap::bvh::parse_bvh;
use gaitkeeper::mocap::{ReadOptions, maybe_decompress};
use std::hint::black_box;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Every shipped BVH as plain text, by name (`07_01`, …).
fn load_files() -> Vec<(String, Vec<u8>)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/cmu-bvh");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&root)
        .expect("data/cmu-bvh")
        .map(|entry| entry.expect("dir entry").path())
        .filter(|path| path.is_dir())
        .flat_map(|dir| {
            std::fs::read_dir(dir)
                .expect("subject dir")
                .map(|entry| entry.expect("dir entry").path())
                .collect::<Vec<_>>()
        })
        .filter(|path| path.to_string_lossy().ends_with(".bvh.gz"))
        .collect();
    paths.sort();
    paths
        .into_iter()
        .map(|path| {
            let mut text = Vec::new();
            let reader = std::io::BufReader::new(std::fs::File::open(&path).expect("bvh"));
            maybe_decompress(reader)
                .expect("gzip")
                .read_to_end(&mut text)
                .expect("bvh text");
            let name = path
                .file_name()
                .unwrap()
                .to_string_lossy()
                .replace(".bvh.gz", "");
            (name, text)
        })
        .collect()
}

fn bvh_read(c: &mut Criterion) {
    let files = load_files();
    let options = ReadOptions::default();
    let mut group = c.benchmark_group("bvh_read");
    group
        .sample_size(20)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));

    let (_, text) = files
        .iter()
        .find(|(name, _)| name == "07_01")
        .expect("07_01");
    group.throughput(Throughput::Bytes(text.len() as u64));
    group.bench_function("07_01", |b| {
        b.iter(|| parse_bvh(black_box(text.as_slice()), &options).expect("parses"))
    });
    group.bench_function("07_01_to_rig", |b| {
        b.iter(|| {
            parse_bvh(black_box(text.as_slice()), &options)
                .expect("parses")
                .to_capture()
        })
    });

    let total: u64 = files.iter().map(|(_, t)| t.len() as u64).sum();
    group.throughput(Throughput::Bytes(total));
    group.bench_function(format!("all_{}_files", files.len()), |b| {
        b.iter(|| {
            for (_, text) in &files {
                black_box(parse_bvh(black_box(text.as_slice()), &options).expect("parses"));
            }
        })
    });
    group.finish();
}

criterion_group!(benches, bvh_read);
criterion_main!(benches);
