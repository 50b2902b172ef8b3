# python -m proact.runtime check: the deployment check (proact.runtime.check).
defaults: [common]
out: outputs/runtime/check
render: true
waive: ""        # figures allowed to read "not measured", comma-separated
threshold: {}    # threshold.<figure>=<limit> (names checked by proact.runtime.check)
sim: {}          # sim.<field>=<value> of the MuJoCo G1 (empty: meshes follow render)
llm: {}          # llm.base_url= llm.model= llm.api_key_env= of the planner's backend
