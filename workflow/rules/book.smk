# Stage 'book': rules to come.
