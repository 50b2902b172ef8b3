# Run folders: outputs/<task>/<stage>/<time>; a sweep (-m) puts one folder per job.
run:
  dir: outputs/${task_name}/${stage}/${now:%Y-%m-%d_%H-%M-%S}
sweep:
  dir: outputs/${task_name}/${stage}/multirun_${now:%Y-%m-%d_%H-%M-%S}
  subdir: ${hydra.job.num}
job:
  chdir: false
job_logging:
  handlers:
    file:
      filename: ${hydra:runtime.output_dir}/train.log
