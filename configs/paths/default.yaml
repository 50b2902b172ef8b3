# Relative paths resolve against the directory the command was started in (the repo root
# in the documented commands), not against the Hydra run folder.
root_dir: ${hydra:runtime.cwd}
data_dir: ${paths.root_dir}/data
output_dir: ${hydra:runtime.output_dir}
