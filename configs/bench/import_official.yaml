# python -m proact.bench import-official: the authors' sessions as a proact suite folder.
src: null              # required: proactbench_40.json
out: null              # required: the suite folder to write
