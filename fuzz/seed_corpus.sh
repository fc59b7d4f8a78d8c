#!/bin/sh
# Fills fuzz/corpus/ with seeds cut from the real CMU files (run from the repository root).
set -eu
data=data/cmu/subjects
mkdir -p fuzz/corpus/parse_amc fuzz/corpus/parse_asf fuzz/corpus/parse_bvh
cp "$data"/07/07.asf "$data"/35/35.asf fuzz/corpus/parse_asf/
zcat "$data"/07/07_01.amc.gz | head -n 2000 > fuzz/corpus/parse_amc/07_01_head2000.amc
zcat "$data"/35/35_01.amc.gz | head -n 300 > fuzz/corpus/parse_amc/35_01_crlf_head300.amc
zcat "$data"/10/10_04.amc.gz | head -n 200 > fuzz/corpus/parse_amc/10_04_cropped_head200.amc
zcat "$data"/07/07_01.amc.gz | head -n 95 > fuzz/corpus/parse_amc/07_01_three_frames.amc
zcat "$data"/07/07_01.amc.gz | head -n 80 > fuzz/corpus/parse_amc/07_01_truncated.amc
zcat data/cmu-bvh/07/07_01.bvh.gz | head -n 200 > fuzz/corpus/parse_bvh/07_01_head200.bvh
zcat data/cmu-bvh/07/07_01.bvh.gz | head -n 190 | sed 's/Frames: 317/Frames: 3/' > fuzz/corpus/parse_bvh/07_01_three_frames.bvh
