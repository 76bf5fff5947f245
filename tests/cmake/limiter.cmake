# limiter tests: registered here by the owner of this area.
