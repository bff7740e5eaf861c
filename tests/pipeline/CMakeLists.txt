# Tests of pipeline/ (added with the stage's implementation).
