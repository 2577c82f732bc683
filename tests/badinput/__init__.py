"""The catalogue of bad inputs (issue 7): each case states the input, the command and the
exact behaviour expected, either a one-line error naming the file and the fix (exit 1, no
traceback) or a warning and a result checked against a truth."""
