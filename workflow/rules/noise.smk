# Stage 'noise': rules to come.
