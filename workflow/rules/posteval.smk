# Stage 'posteval': rules to come.
