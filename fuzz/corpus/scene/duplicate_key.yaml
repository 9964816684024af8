pile: {count: 60, count: 70}
