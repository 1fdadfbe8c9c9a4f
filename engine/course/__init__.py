"""The course kit: the labs' handouts generated from the project's own source, and their grader."""
