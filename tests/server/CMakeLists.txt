# Tests of server/ (added with the stage's implementation).
