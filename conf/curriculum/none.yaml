# No curriculum: landmarks within env.limit from the first iteration.
name: null
