"""Files in and out: the study model and loader, the trajectory writer, resuming a
file and describing one."""
