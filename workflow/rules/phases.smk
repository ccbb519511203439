# Stage 'phases': rules to come.
