"""What every package of uvms needs and nothing in it depends on: the user-error type and the text
helpers of one-line messages. It imports only the standard library, and every FMU carries it."""
