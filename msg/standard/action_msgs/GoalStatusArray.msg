# An array of goal statuses.
GoalStatus[] status_list
