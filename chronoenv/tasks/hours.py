"""When the tasks' episodes start by default (their "start_hours" and "start_days" settings);
a module of constants, so the command line reads them without loading any task."""

# Hours (local time) in which the synthetic office's doors are open: when searches and navigation
# episodes start.
WORKING_HOURS = (8.0, 18.0)
# The days every task's episodes start on (its "start_days" setting).
START_DAYS = "weekdays"
