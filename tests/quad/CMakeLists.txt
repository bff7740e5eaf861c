# Tests of quad/ (added with the stage's implementation).
