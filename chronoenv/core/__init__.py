"""The core: the time grid (`timegrid`), the processes bound to a map's elements
(`processes`), the `World` (`world`), forecasts built from predictors (`forecast`, with their
disk cache `forecast_cache`), the model specs (`models`) and the map renderer (`render`)."""
