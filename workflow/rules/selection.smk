# Stage 'selection': rules to come.
