# no Lightning logger (loss_history.csv and results.json are still written)
