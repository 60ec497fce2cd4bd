"""The tasks, each defined once (its rules, episodes, cost and planner agents), one module per
task: navigation (`navigation.NavigationTask`, "nav"), the info terminal
(`terminal.TerminalTask`, "terminal"), person search (`search.SearchTask`, "search") and the
day schedule (`day.DayScheduleTask`, "schedule"); `catalog.TASKS` lists them by name and
`base` holds what they share. Their Gymnasium envs (`chronoenv.envs`), `chronoenv compare`'s
rows and the RL baselines (`planners.rl.baselines`) all run these definitions.

Importing this package (or `chronoenv.tasks.hours`) loads no task, world or model.
"""
